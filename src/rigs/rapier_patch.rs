//! The seed's clamped-patch indentation on rapier3d's own soft bodies, the
//! peer the engine is benchmarked against (issue 3: "rapier3d 0.36's own
//! soft bodies … on the same clamped-patch indentation").
//!
//! rapier's soft bodies are volumetric (tetrahedral cells) or cloth made of
//! distance constraints; they have no membrane element. The patch is
//! therefore a thin volumetric layer: the same log-graded annulus as
//! [`super::patch::indent_stepped`] ([`crate::engine::mesh::annulus`]),
//! extruded to thickness `t` as one layer of prisms, each split into three
//! tetrahedra (diagonals chosen by global node order, so neighbouring prisms
//! conform). Cells use rapier's `SoftBodyCellModel::NeoHookean` (stable
//! neo-Hookean, Smith et al. 2018) with its implicit `SoftBodySolver::Fem`
//! (requires rapier's `fem` feature). Matching the membrane neo-Hookean law
//! `w = μ/2 (I1 + 1/I2 − 3)` (an incompressible sheet of shear modulus
//! `μ/t`): 3-D shear modulus `G = μ/t`, Poisson's ratio 0.49 (nearly
//! incompressible; rapier requires < 0.5), Young's modulus `E = 2G(1 + ν)`.
//!
//! Boundary conditions as in the seed (stuck probe, clamped rim): both
//! layers of the rim ring are pinned; both layers of the probe ring are
//! attached (rapier's particle–rigid-body attachments) to a kinematic body
//! that moves down the ramp. The probe force is the attachments' impulse
//! over the last substep divided by the substep.
//!
//! Units inside rapier: mm, kg, s, so forces come out in kg·mm/s² = 1e-3 N
//! and a modulus in N/mm² is 1e3 rapier units.

use super::patch::{Ramp, SteppedRun, STEPPED_AREAL_DENSITY};
use crate::engine::mesh::annulus;
use crate::mechanics::membrane::Geometry;
use glam::DVec3;
use rapier3d_f64::prelude::{
    PhysicsWorld, RigidBodyBuilder, SoftBodyBuilder, SoftBodyCellModel, SoftBodyMaterial, SoftBodySolver,
};

/// Poisson's ratio of the thin layer (rapier needs it below 0.5).
pub const LAYER_POISSON: f64 = 0.49;

/// N per rapier force unit (kg·mm/s²).
const NEWTON_PER_UNIT: f64 = 1e-3;

/// The thin volumetric layer: node positions (mm), tetrahedra (positively
/// oriented), and for each node its ring index (0 = probe edge).
pub fn layer_mesh(geometry: Geometry, resolution: usize, thickness: f64) -> (Vec<DVec3>, Vec<[u32; 4]>, Vec<usize>) {
    let (mesh, ring) = annulus(geometry.probe_radius, geometry.clamp_radius, resolution);
    let n = mesh.vertices.len();
    let mut nodes = Vec::with_capacity(2 * n);
    for z in [-0.5 * thickness, 0.5 * thickness] {
        nodes.extend(mesh.vertices.iter().map(|p| DVec3::new(p[0], p[1], z)));
    }
    let rings = ring.iter().chain(ring.iter()).copied().collect();
    let mut tets = Vec::with_capacity(3 * mesh.triangles.len());
    for t in &mesh.triangles {
        let mut v = *t;
        v.sort_unstable();
        let [a, b, c] = v.map(|i| i as u32);
        let top = |i: u32| i + n as u32;
        // Each quad side is cut from the lower-indexed bottom node to the
        // higher-indexed top node, a rule both prisms sharing it follow.
        for tet in [[a, b, c, top(c)], [a, b, top(b), top(c)], [a, top(a), top(b), top(c)]] {
            tets.push(positively_oriented(tet, &nodes));
        }
    }
    (nodes, tets, rings)
}

fn positively_oriented(t: [u32; 4], x: &[DVec3]) -> [u32; 4] {
    let [a, b, c, d] = t.map(|i| x[i as usize]);
    if (b - a).cross(c - a).dot(d - a) < 0.0 {
        [t[0], t[2], t[1], t[3]]
    } else {
        t
    }
}

/// The stepped indentation of [`super::patch::indent_stepped`] on rapier's
/// FEM soft body: the same annulus at `resolution`, as a layer of thickness
/// `thickness` (mm), membrane modulus `mu` (N/mm) of the neo-Hookean law,
/// the same ramp, rapier's defaults otherwise (4 substeps, FEM linear
/// tolerance 1e-5 with at most 20 conjugate-gradient iterations). Only the
/// first `run_steps` steps of the ramp are taken (all of them when it is
/// `ramp.steps` or more): rapier's FEM bodies step slowly enough that a
/// speed-only figure on a long ramp wants a prefix.
pub fn indent_rapier(
    mu: f64,
    geometry: Geometry,
    resolution: usize,
    thickness: f64,
    ramp: &Ramp,
    run_steps: usize,
) -> SteppedRun {
    let (nodes, tets, ring) = layer_mesh(geometry, resolution, thickness);
    let last_ring = *ring.iter().max().unwrap_or(&0);
    let volume_density = STEPPED_AREAL_DENSITY / thickness;
    let mut masses = vec![0.0; nodes.len()];
    for t in &tets {
        let [a, b, c, d] = t.map(|i| nodes[i as usize]);
        let v = (b - a).cross(c - a).dot(d - a) / 6.0;
        for &i in t {
            masses[i as usize] += volume_density * v / 4.0;
        }
    }
    let shear = mu / thickness * 1e3;
    let material = SoftBodyMaterial {
        young_modulus: 2.0 * shear * (1.0 + LAYER_POISSON),
        poisson_ratio: LAYER_POISSON,
        ..Default::default()
    };
    let pinned: Vec<u32> = (0..nodes.len()).filter(|&i| ring[i] == last_ring).map(|i| i as u32).collect();
    let probe_ring: Vec<usize> = (0..nodes.len()).filter(|&i| ring[i] == 0).collect();
    let builder = SoftBodyBuilder::new(nodes.clone())
        .masses(masses)
        .cells(tets.clone())
        .cell_model(SoftBodyCellModel::NeoHookean)
        .solver(SoftBodySolver::Fem)
        .material(material)
        .pinned_particles(pinned)
        .no_surface_collider()
        .can_sleep(false);

    let mut world = PhysicsWorld::new();
    world.gravity = DVec3::ZERO;
    world.integration_parameters.dt = ramp.dt;
    world.integration_parameters.soft_bodies.max_extra_substeps = 0;
    let probe = world.bodies.insert(RigidBodyBuilder::kinematic_position_based().build());
    let handle = world.insert_soft_body(builder);
    {
        let sb = &mut world.soft_bodies[handle];
        for &i in &probe_ring {
            sb.attach_particle(i, probe, &world.bodies);
        }
    }
    let substep = ramp.dt / world.integration_parameters.num_solver_iterations.max(1) as f64;
    let mut samples = vec![];
    let started = std::time::Instant::now();
    let steps = run_steps.min(ramp.steps);
    for s in 1..=steps {
        let d = ramp.depth(s);
        if let Some(b) = world.bodies.get_mut(probe) {
            b.set_next_kinematic_translation(DVec3::new(0.0, 0.0, d));
        }
        world.step();
        if ramp.samples_at(s) {
            // The attachments' impulses act on the particles towards the
            // probe (−z while it lifts them); the probe force resisting the
            // lift, as keyhole reports it, is the opposite.
            let impulse: DVec3 =
                world.soft_bodies[handle].particle_attachments().iter().map(|a| a.impulse()).sum::<DVec3>();
            samples.push((d, -impulse.z / substep * NEWTON_PER_UNIT));
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    SteppedRun {
        nodes: nodes.len(),
        elements: tets.len(),
        steps,
        seconds,
        samples,
        max_iterations: 0,
        max_residual: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layer_tets_are_positive_and_fill_the_layer() {
        let g = Geometry::SEED_RIG;
        let t = 0.5;
        let (x, tets, _) = layer_mesh(g, 12, t);
        let vol: f64 = tets
            .iter()
            .map(|c| {
                let [a, b, c, d] = c.map(|i| x[i as usize]);
                let v = (b - a).cross(c - a).dot(d - a) / 6.0;
                assert!(v > 0.0);
                v
            })
            .sum();
        // The polygonal annulus is a little smaller than the round one.
        let (mesh, _) = annulus(g.probe_radius, g.clamp_radius, 12);
        let area: f64 = mesh
            .triangles
            .iter()
            .map(|tr| {
                let [p, q, r] = tr.map(|n| mesh.vertices[n]);
                0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])).abs()
            })
            .sum();
        assert!((vol - area * t).abs() < 1e-9 * vol, "{vol} vs {}", area * t);
    }
}
