//! Seed 001's experiment on the tissue engine: a closed capsule of membrane
//! triangles filled with incompressible liquid, squeezed quasi-statically
//! between two rigid, frictionless, parallel plates, for the cross-check
//! against the axisymmetric solver of [`crate::mechanics::membrane::compression`].
//!
//! This module owns the capsule (an [`icosphere`] of membrane), the plates (kinematic
//! rapier3d bodies in a [`RigidWorld`], their cuboid colliders queried by
//! parry3d), the plate-contact penalty field, the symmetry pins that remove
//! the rigid motions the frictionless plates leave free, and the squeeze
//! itself. The liquid is the volume constraint of [`crate::engine::volume`];
//! its multiplier is the internal pressure, an output compared with the
//! axisymmetric pressure.
//!
//! Contact follows the instruments ([`crate::sim::instrument`]): a node inside a
//! plate collider is pulled back to the collider's surface by a stiff spring,
//! inside the implicit solve. The plate force is the sum of those springs on
//! the upper plate.

use crate::engine::capsule::Capsule;
use crate::engine::mesh::{icosphere, TriMesh};
use crate::engine::solver::{EngineError, ForceField, HessianSink, NewtonOptions, TissueSystem, V3};
use crate::engine::volume::{equilibrate_at_volume, EnclosedVolume};
use crate::mechanics::material::MembraneLaw;
use crate::sim::instrument::{dv, penalty_accumulate, penalty_energy};
use crate::sim::world::RigidWorld;
use glam::DVec3;
use rapier3d_f64::math::Pose;
use rapier3d_f64::prelude::{ColliderBuilder, ColliderHandle, RigidBodyBuilder, RigidBodyHandle, SharedShape};
use std::sync::{Arc, RwLock};

/// Zero-length springs along fixed directions: `k/2 ((x_n − x_n⁰)·d)²`. Used
/// to pin the rigid motions a problem leaves free at nodes whose motion along
/// `d` is zero by symmetry, so that they exert no force at the solution.
pub struct Pins {
    /// (node, reference position, unit direction).
    pub pins: Vec<(usize, V3, V3)>,
    pub stiffness: f64,
}

impl Pins {
    fn stretch(&self, x: &[V3], &(n, p, d): &(usize, V3, V3)) -> f64 {
        (0..3).map(|i| (x[n][i] - p[i]) * d[i]).sum()
    }
}

impl ForceField for Pins {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.pins.iter().map(|p| vec![p.0]).collect()
    }
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        Ok(self.pins.iter().map(|p| 0.5 * self.stiffness * self.stretch(x, p).powi(2)).sum())
    }
    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        let k = self.stiffness;
        let mut hess = hess;
        for (s, pin) in self.pins.iter().enumerate() {
            let (n, _, d) = *pin;
            let e = self.stretch(x, pin);
            for i in 0..3 {
                grad[n][i] += k * e * d[i];
            }
            if let Some(h) = hess.as_deref_mut() {
                let block: [f64; 9] = std::array::from_fn(|ij| k * d[ij / 3] * d[ij % 3]);
                h.add_stencil(s, &block);
            }
        }
        self.energy(x)
    }
}

/// The two plates as parry shapes at their current poses (read from the
/// rapier world), shared with the contact field.
type PlateShapes = Arc<RwLock<Vec<(SharedShape, Pose)>>>;

/// Penalty contact of capsule nodes with the plates.
pub struct PlateContact {
    plates: PlateShapes,
    pub nodes: Vec<usize>,
    /// Penalty stiffness per node (N/mm).
    pub stiffness: f64,
}

impl PlateContact {
    fn closest_in(plates: &[(SharedShape, Pose)], p: DVec3) -> Option<(usize, DVec3)> {
        plates
            .iter()
            .enumerate()
            .filter_map(|(k, (s, pose))| {
                let pr = s.project_point(pose, p, false);
                pr.is_inside.then_some((k, pr.point))
            })
            .max_by(|a, b| (a.1 - p).length_squared().total_cmp(&(b.1 - p).length_squared()))
    }

    fn shapes(&self) -> std::sync::RwLockReadGuard<'_, Vec<(SharedShape, Pose)>> {
        self.plates.read().unwrap_or_else(|e| e.into_inner())
    }

    /// Force each plate exerts on the capsule, and the nodes touching it.
    pub fn reactions(&self, x: &[V3]) -> Vec<(DVec3, usize)> {
        let plates = self.shapes();
        let mut out = vec![(DVec3::ZERO, 0); plates.len()];
        for &n in &self.nodes {
            let p = dv(x[n]);
            if let Some((k, q)) = Self::closest_in(&plates, p) {
                out[k].0 += (q - p) * self.stiffness;
                out[k].1 += 1;
            }
        }
        out
    }
}

impl ForceField for PlateContact {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.nodes.iter().map(|&n| vec![n]).collect()
    }
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        let plates = self.shapes();
        Ok(penalty_energy(&self.nodes, x, self.stiffness, |p| Self::closest_in(&plates, p).map(|(_, q)| q)))
    }
    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        let plates = self.shapes();
        Ok(penalty_accumulate(&self.nodes, x, grad, hess, self.stiffness, |p| {
            Self::closest_in(&plates, p).map(|(_, q)| q)
        }))
    }
}

/// Accuracy controls of the squeeze.
#[derive(Debug, Clone, Copy)]
pub struct PlateOptions {
    /// Icosphere refinement level (4: 2,562 nodes, 5,120 triangles).
    pub subdivisions: usize,
    /// Contact penalty per node in units of the law's modulus `μ` (N/mm per N/mm).
    pub contact_stiffness: f64,
    /// Largest approach increment of the continuation.
    pub max_step: f64,
    /// Relative volume error accepted.
    pub volume_tol: f64,
    /// Newton force tolerance in units of `μ r0`.
    pub force_tol: f64,
}

impl Default for PlateOptions {
    fn default() -> Self {
        Self { subdivisions: 4, contact_stiffness: 1000.0, max_step: 0.05, volume_tol: 1e-7, force_tol: 1e-9 }
    }
}

/// One quasi-static state of the squeezed capsule (dimensionless like
/// [`crate::mechanics::membrane::compression::CompressionSolution`]: forces over
/// `μ r0`, pressure over `μ/r0`, lengths over `r0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatePoint {
    /// Approach `α = 1 − η̄/(r0 λs)`.
    pub alpha: f64,
    /// Force of the upper plate on the capsule, `F/(μ r0)`.
    pub force: f64,
    /// Same for the lower plate (equal by equilibrium; reported as a check).
    pub force_lower: f64,
    /// Internal pressure `P r0/μ` (the volume multiplier).
    pub pressure: f64,
    /// Equatorial radius `ρ̄/r0`: the largest distance of a node from the axis.
    pub lateral_extension: f64,
    /// Nodes touching the upper plate.
    pub contact_nodes: usize,
    /// Largest `|z| − η̄` over the nodes: penetration into a plate (over r0).
    pub penetration: f64,
    pub volume_error: f64,
    pub pressure_iterations: usize,
}

/// The capsule between two plates.
pub struct PlateScene<'l> {
    pub mesh: TriMesh,
    /// Current node positions (mm).
    pub x: Vec<V3>,
    system: TissueSystem<'l>,
    volume: EnclosedVolume,
    contact_nodes: Vec<usize>,
    plates_shared: PlateShapes,
    contact_stiffness: f64,
    world: RigidWorld,
    plate_bodies: [RigidBodyHandle; 2],
    plate_colliders: [ColliderHandle; 2],
    radius: f64,
    prestretch: f64,
    /// Volume enclosed by the stress-free mesh.
    mesh_volume: f64,
    modulus: f64,
    alpha: f64,
    options: PlateOptions,
    /// Half thickness of the plates (mm); their inner faces are at `±η̄`.
    plate_half: f64,
}

impl<'l> PlateScene<'l> {
    /// A capsule of radius `radius` (mm) of membrane law `law`, inflated by
    /// `prestretch` (`λs ≥ 1`, the volume held is the mesh's times `λs³`),
    /// between plates just touching it (`α = 0`).
    pub fn new<L: MembraneLaw + ?Sized>(
        law: &'l L,
        radius: f64,
        prestretch: f64,
        options: PlateOptions,
    ) -> Result<Self, EngineError> {
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(EngineError::Invalid(format!("capsule radius {radius} mm must be positive")));
        }
        if !(1.0..3.0).contains(&prestretch) {
            return Err(EngineError::Invalid(format!("prestretch {prestretch} must lie in [1, 3)")));
        }
        let mesh = icosphere(radius, options.subdivisions);
        let n = mesh.vertices.len();
        let mu = law.modulus();
        let capsule = Capsule::new(law, &mesh)?;
        let volume = EnclosedVolume::new(&mesh)?;
        let mesh_volume = volume.target();
        let volume = volume.with_target(mesh_volume * prestretch.powi(3))?;
        // Laplace's law for the inflated sphere: P = 2 t(λs, λs)/(r0 λs²).
        let t = law.tensions(prestretch, prestretch)?.t1;
        volume.set_pressure(2.0 * t / (radius * prestretch * prestretch));
        let x: Vec<V3> = mesh.vertices.iter().map(|p| p.map(|c| c * prestretch)).collect();
        // Symmetry pins: the poles stay on the axis, an equator node stays in
        // its meridian plane (the mesh is symmetric under the reflection in
        // that plane combined with z → −z, which maps the node to itself).
        let north = 0;
        let south = 11;
        let equator = (0..n)
            .filter(|&i| mesh.vertices[i][2].abs() < 1e-12 * radius)
            .max_by(|&a, &b| mesh.vertices[a][0].total_cmp(&mesh.vertices[b][0]))
            .ok_or_else(|| EngineError::Invalid("the icosphere needs at least one subdivision".into()))?;
        let e = mesh.vertices[equator];
        let r_e = e[0].hypot(e[1]);
        let tangent = [-e[1] / r_e, e[0] / r_e, 0.0];
        let k_pin = options.contact_stiffness * mu;
        let pins = Pins {
            pins: vec![
                (north, x[north], [1.0, 0.0, 0.0]),
                (north, x[north], [0.0, 1.0, 0.0]),
                (south, x[south], [1.0, 0.0, 0.0]),
                (south, x[south], [0.0, 1.0, 0.0]),
                (equator, x[equator], tangent),
            ],
            stiffness: k_pin,
        };
        // The plates: kinematic rapier bodies with thick cuboid colliders.
        let plate_half = radius;
        let eta = radius * prestretch;
        let mut world = RigidWorld::new();
        let mut bodies = vec![];
        let mut colliders = vec![];
        for sign in [1.0, -1.0] {
            let pose = Pose::from_translation(DVec3::new(0.0, 0.0, sign * (eta + plate_half)));
            let body = world.physics.bodies.insert(RigidBodyBuilder::kinematic_position_based().pose(pose).build());
            let collider =
                ColliderBuilder::cuboid(3.0 * radius * prestretch, 3.0 * radius * prestretch, plate_half).build();
            let h = world.physics.colliders.insert_with_parent(collider, body, &mut world.physics.bodies);
            bodies.push(body);
            colliders.push(h);
        }
        let plates_shared: PlateShapes = Arc::new(RwLock::new(vec![]));
        let contact_nodes: Vec<usize> = (0..n).collect();
        let k_contact = options.contact_stiffness * mu;
        let contact =
            PlateContact { plates: plates_shared.clone(), nodes: contact_nodes.clone(), stiffness: k_contact };
        let fields: Vec<Box<dyn ForceField + 'l>> =
            vec![Box::new(capsule), Box::new(volume.clone()), Box::new(contact), Box::new(pins)];
        let system = TissueSystem::new(&vec![false; n], fields)?;
        let mut scene = Self {
            mesh,
            x,
            system,
            volume,
            contact_nodes,
            plates_shared,
            contact_stiffness: k_contact,
            world,
            plate_bodies: [bodies[0], bodies[1]],
            plate_colliders: [colliders[0], colliders[1]],
            radius,
            prestretch,
            mesh_volume,
            modulus: mu,
            alpha: 0.0,
            options,
            plate_half,
        };
        scene.sync_plates();
        Ok(scene)
    }

    /// Copies the plate colliders' poses from the rapier world into the
    /// contact field.
    fn sync_plates(&mut self) {
        let shapes = self
            .plate_colliders
            .iter()
            .filter_map(|&h| self.world.physics.colliders.get(h))
            .map(|c| (c.shared_shape().clone(), *c.position()))
            .collect();
        *self.plates_shared.write().unwrap_or_else(|e| e.into_inner()) = shapes;
    }

    /// Half gap `η̄` at approach `α`.
    fn half_gap(&self, alpha: f64) -> f64 {
        self.radius * self.prestretch * (1.0 - alpha)
    }

    /// Moves the plates (through rapier) to approach `α`.
    fn move_plates(&mut self, alpha: f64) {
        let eta = self.half_gap(alpha);
        for (k, sign) in [1.0, -1.0].into_iter().enumerate() {
            if let Some(b) = self.world.physics.bodies.get_mut(self.plate_bodies[k]) {
                b.set_next_kinematic_position(Pose::from_translation(DVec3::new(
                    0.0,
                    0.0,
                    sign * (eta + self.plate_half),
                )));
            }
        }
        self.world.step(1e-3);
        self.sync_plates();
    }

    /// The inner faces of the plates as rapier has them (mm): `(upper, lower)`.
    pub fn plate_faces(&self) -> (f64, f64) {
        let z = |k: usize| {
            self.world.physics.bodies.get(self.plate_bodies[k]).map_or(f64::NAN, |b| b.position().translation.z)
        };
        (z(0) - self.plate_half, z(1) + self.plate_half)
    }

    /// Squeezes to approach `alpha` (from the current one, in steps of at
    /// most `max_step`) and returns the state there.
    pub fn squeeze_to(&mut self, alpha: f64) -> Result<PlatePoint, EngineError> {
        if !(0.0..0.95).contains(&alpha) {
            return Err(EngineError::Invalid(format!("approach {alpha} must lie in [0, 0.95)")));
        }
        let steps = ((alpha - self.alpha).abs() / self.options.max_step).ceil().max(1.0) as usize;
        let start = self.alpha;
        let mut last = None;
        for s in 1..=steps {
            let a = start + (alpha - start) * s as f64 / steps as f64;
            last = Some(self.step_to(a)?);
        }
        last.ok_or_else(|| EngineError::Invalid("no step".into()))
    }

    fn step_to(&mut self, alpha: f64) -> Result<PlatePoint, EngineError> {
        let (eta_old, eta_new) = (self.half_gap(self.alpha), self.half_gap(alpha));
        // Predictor: flatten by the gap ratio, widen to keep the volume.
        let (sz, sr) = (eta_new / eta_old, (eta_old / eta_new).sqrt());
        for p in &mut self.x {
            p[0] *= sr;
            p[1] *= sr;
            p[2] *= sz;
        }
        self.move_plates(alpha);
        self.alpha = alpha;
        self.solve_here()
    }

    fn state(&self, volume_error: f64, pressure_iterations: usize) -> PlatePoint {
        let contact = PlateContact {
            plates: self.plates_shared.clone(),
            nodes: self.contact_nodes.clone(),
            stiffness: self.contact_stiffness,
        };
        let r = contact.reactions(&self.x);
        let (mu, r0) = (self.modulus, self.radius);
        let eta = self.half_gap(self.alpha);
        let rho = self.x.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
        let pen = self.x.iter().map(|p| p[2].abs() - eta).fold(f64::MIN, f64::max);
        PlatePoint {
            alpha: self.alpha,
            force: -r[0].0.z / (mu * r0),
            force_lower: r[1].0.z / (mu * r0),
            pressure: self.volume.pressure() * r0 / mu,
            lateral_extension: rho / r0,
            contact_nodes: r[0].1,
            penetration: pen / r0,
            volume_error,
            pressure_iterations,
        }
    }

    /// Changes the capsule's pre-inflation to `prestretch` with the plates
    /// where they are (in `steps` volume steps): the liquid volume becomes
    /// the mesh's times `λs³` and the approach `α = 1 − η̄/(r0 λs)` follows.
    /// This is how an unstressed capsule reaches an approach whose path from
    /// first contact would cross the wrinkled range (α < 0.206 for λs = 1,
    /// where no taut equilibrium exists and a membrane without bending
    /// stiffness has none to converge to): squeeze an inflated capsule, then
    /// deflate it between the plates.
    pub fn set_prestretch(&mut self, prestretch: f64, steps: usize) -> Result<PlatePoint, EngineError> {
        if !(1.0..3.0).contains(&prestretch) {
            return Err(EngineError::Invalid(format!("prestretch {prestretch} must lie in [1, 3)")));
        }
        let eta = self.half_gap(self.alpha);
        let (start, steps) = (self.prestretch, steps.max(1));
        let mut last = None;
        for k in 1..=steps {
            let ls = start + (prestretch - start) * k as f64 / steps as f64;
            // Predictor: the volume change goes into the width.
            let sr = (ls / self.prestretch).powf(1.5);
            for p in &mut self.x {
                p[0] *= sr;
                p[1] *= sr;
            }
            self.prestretch = ls;
            self.alpha = 1.0 - eta / (self.radius * ls);
            self.volume.set_target(self.mesh_volume * ls.powi(3))?;
            last = Some(self.solve_here()?);
        }
        last.ok_or_else(|| EngineError::Invalid("no step".into()))
    }

    fn solve_here(&mut self) -> Result<PlatePoint, EngineError> {
        let mu = self.modulus;
        let r0 = self.radius;
        let opts = NewtonOptions { force_tol: self.options.force_tol * mu * r0, max_iterations: 100 };
        let dp = 0.05 * mu / r0;
        let solve =
            equilibrate_at_volume(&mut self.system, &self.volume, &mut self.x, opts, dp, self.options.volume_tol)?;
        Ok(self.state(solve.volume_error, solve.pressure_iterations))
    }

    /// Current pre-inflation and approach.
    pub fn prestretch_and_approach(&self) -> (f64, f64) {
        (self.prestretch, self.alpha)
    }

    /// The volume field (pressure and volume of the current state).
    pub fn volume(&self) -> &EnclosedVolume {
        &self.volume
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plates_follow_rapier_and_push_nodes_out() {
        let law = crate::mechanics::material::NeoHookean::new(1.0).unwrap();
        let mut s = PlateScene::new(&law, 1.0, 1.0, PlateOptions { subdivisions: 1, ..Default::default() }).unwrap();
        s.move_plates(0.1);
        let (up, lo) = s.plate_faces();
        assert!((up - 0.9).abs() < 1e-12 && (lo + 0.9).abs() < 1e-12, "{up} {lo}");
        let contact = PlateContact { plates: s.plates_shared.clone(), nodes: vec![0], stiffness: 10.0 };
        let x = vec![[0.0, 0.0, 0.95]];
        let mut g = vec![[0.0; 3]];
        let e = contact.accumulate(&x, &mut g, None).unwrap();
        assert!((e - 0.5 * 10.0 * 0.05f64.powi(2)).abs() < 1e-12);
        assert!((g[0][2] - 0.5).abs() < 1e-12);
    }
}
