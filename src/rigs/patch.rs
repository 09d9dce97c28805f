//! The seed's rig on the finite-element engine: a flat circular capsule patch
//! clamped at radius `A`, indented quasi-statically by a flat probe of radius
//! `a` to which the membrane sticks (boundary conditions (4.2)–(4.3) of seed
//! 000). The probe force is the reaction `dE/dd` on the stuck nodes. With
//! stuck contact only the annulus `a ≤ R ≤ A` deforms (the disc under the
//! probe moves rigidly and stores no energy), so only the annulus is meshed.

use crate::engine::capsule::Capsule;
use crate::engine::mesh::{annulus, disc, TriMesh};
use crate::engine::solver::{EngineError, NewtonOptions, TissueSystem};
use crate::mechanics::material::MembraneLaw;
use crate::mechanics::membrane::Geometry;
use crate::progress::Progress;
use crate::sim::instrument::{instrument_set, node_points, Contact, Instrument, TipShape, TrocarPose};
use glam::DVec3;

/// Default mesh resolution: nodes around each ring (64 → 25 rings, 1,600 nodes).
pub const DEFAULT_RESOLUTION: usize = 64;

/// Refuses a resolution outside [`crate::bounds::PATCH_RESOLUTION_RANGE`]
/// (the mesh grows as its square), before any mesh is built.
pub(crate) fn check_resolution(resolution: usize) -> Result<(), EngineError> {
    crate::bounds::count_in_range("patch resolution", resolution, crate::bounds::PATCH_RESOLUTION_RANGE)
        .map(|_| ())
        .map_err(|e| EngineError::Invalid(e.to_string()))
}

/// One quasi-static state of the patch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchPoint {
    pub depth: f64,
    /// Probe force (N): the z-reaction summed over the stuck nodes.
    pub force: f64,
    pub newton_iterations: usize,
    pub residual: f64,
}

/// Starting guess for depth `d`: from flat, the logarithmic profile of a
/// tensioned membrane; from the solution at `previous` depth, that solution
/// rescaled (`z ∝ d`, in-plane displacement `∝ d²`, as in the Föppl regime).
fn predict(x: &mut [[f64; 3]], reference: &[[f64; 3]], previous: Option<f64>, d: f64, geometry: Geometry) {
    let (a, big_a) = (geometry.probe_radius, geometry.clamp_radius);
    match previous {
        None => {
            let log_span = (big_a / a).ln();
            for (p, r0) in x.iter_mut().zip(reference) {
                let r = r0[0].hypot(r0[1]).max(a);
                p[2] = d * (big_a / r).ln().max(0.0) / log_span;
            }
        }
        Some(d0) => {
            let s = d / d0;
            for (p, r0) in x.iter_mut().zip(reference) {
                for i in 0..2 {
                    p[i] = r0[i] + s * s * (p[i] - r0[i]);
                }
                p[2] *= s;
            }
        }
    }
}

/// Result of [`indent_stuck`].
#[derive(Debug, Clone)]
pub struct PatchRun {
    pub points: Vec<PatchPoint>,
    /// Reference mesh of the annulus.
    pub mesh: TriMesh,
    /// Deformed meridian `(r, z)` along θ = 0 at each depth listed in
    /// `profile_depths`, as `(depth, points)`.
    pub profiles: Vec<(f64, Vec<(f64, f64)>)>,
}

/// Indents the patch through `depths` (ascending, > 0) and returns the force
/// at each, continuing from one depth to the next (each start is the previous
/// solution rescaled: `z ∝ d`, in-plane displacement `∝ d²`).
pub fn indent_stuck<L: MembraneLaw + ?Sized>(
    law: &L,
    geometry: Geometry,
    resolution: usize,
    depths: &[f64],
    profile_depths: &[f64],
    progress: Option<&dyn Progress>,
) -> Result<PatchRun, EngineError> {
    check_resolution(resolution)?;
    let (a, big_a) = (geometry.probe_radius, geometry.clamp_radius);
    let (mesh, ring) = annulus(a, big_a, resolution);
    let last_ring = *ring.iter().max().unwrap_or(&0);
    let fixed: Vec<bool> = ring.iter().map(|&r| r == 0 || r == last_ring).collect();
    let probe: Vec<usize> = (0..ring.len()).filter(|&n| ring[n] == 0).collect();
    let capsule = Capsule::new(law, &mesh)?;
    let mut system = TissueSystem::new(&fixed, vec![Box::new(capsule)])?;
    // Force tolerance relative to the law's natural force scale μ·A.
    let opts = NewtonOptions { force_tol: 1e-10 * law.modulus() * big_a, max_iterations: 80 };
    let reference = mesh.vertices.clone();
    let mut x = reference.clone();
    let mut grad = vec![[0.0; 3]; x.len()];
    let mut out = Vec::with_capacity(depths.len());
    let mut profiles = vec![];
    // Nodes on the ray θ = 0, ordered outward.
    let meridian: Vec<usize> = (0..ring.len()).filter(|&n| reference[n][1] == 0.0 && reference[n][0] > 0.0).collect();
    let mut prev_depth: Option<f64> = None;
    for &d in depths {
        predict(&mut x, &reference, prev_depth, d, geometry);
        for &n in &probe {
            x[n] = [reference[n][0], reference[n][1], d];
        }
        let report = system.equilibrate(&mut x, opts)?;
        system.energy_and_forces(&x, &mut grad)?;
        let force: f64 = probe.iter().map(|&n| grad[n][2]).sum();
        out.push(PatchPoint { depth: d, force, newton_iterations: report.iterations, residual: report.residual });
        if profile_depths.contains(&d) {
            profiles.push((d, meridian.iter().map(|&n| (x[n][0].hypot(x[n][1]), x[n][2])).collect()));
        }
        prev_depth = Some(d);
        if let Some(p) = progress {
            p.advance(1);
        }
    }
    Ok(PatchRun { points: out, mesh, profiles })
}

/// The same rig with frictionless sliding contact: the whole disc is meshed
/// and the flat probe (a parry3d cylinder through a trocar on the axis) only
/// pushes; the membrane may slide over its face and wrap its edge. The probe
/// force is the contact reaction along the shaft.
pub fn indent_sliding<L: MembraneLaw + ?Sized>(
    law: &L,
    geometry: Geometry,
    resolution: usize,
    depths: &[f64],
    progress: Option<&dyn Progress>,
) -> Result<PatchRun, EngineError> {
    check_resolution(resolution)?;
    let (a, big_a) = (geometry.probe_radius, geometry.clamp_radius);
    let (mesh, ring, probe_ring) = disc(a, big_a, resolution);
    let rim = *ring.iter().max().unwrap_or(&0);
    let fixed: Vec<bool> = ring.iter().map(|&r| r == rim).collect();
    let reference = mesh.vertices.clone();
    // Stiff enough that the penetration (force / stiffness) stays ~1e-4 of the depth.
    let stiffness = 2e3 * law.modulus();
    let probe_at = |d: f64| Instrument {
        shape: TipShape::FlatProbe { radius: a },
        pose: TrocarPose {
            pivot: DVec3::new(0.0, 0.0, -100.0),
            direction: DVec3::Z,
            insertion: 100.0 + d,
            roll: 0.0,
            jaw: 0.0,
        },
    };
    let nodes: Vec<usize> = (0..ring.len()).filter(|&n| ring[n] != rim).collect();
    // The active contact set makes the energy piecewise smooth: Newton stalls
    // near round-off sooner than for the stuck case, so the tolerance is looser
    // (still ~1e-7 of the probe force).
    let opts = NewtonOptions { force_tol: 1e-7 * law.modulus() * big_a, max_iterations: 100 };
    let mut x = reference.clone();
    let mut out = Vec::with_capacity(depths.len());
    let mut prev_depth: Option<f64> = None;
    for &d in depths {
        predict(&mut x, &reference, prev_depth, d, geometry);
        let capsule = Capsule::new(law, &mesh)?;
        let contact =
            Contact { instruments: instrument_set(vec![probe_at(d)]), points: node_points(&nodes), stiffness };
        let mut system = TissueSystem::new(&fixed, vec![Box::new(capsule), Box::new(contact)])?;
        let report = system.equilibrate(&mut x, opts)?;
        let contact =
            Contact { instruments: instrument_set(vec![probe_at(d)]), points: node_points(&nodes), stiffness };
        let force = -contact.reactions(&x)[0].force.z;
        out.push(PatchPoint { depth: d, force, newton_iterations: report.iterations, residual: report.residual });
        prev_depth = Some(d);
        if let Some(p) = progress {
            p.advance(1);
        }
    }
    let _ = probe_ring;
    Ok(PatchRun { points: out, mesh, profiles: vec![] })
}

/// Result of a time-stepped indentation ([`indent_stepped`] and the rapier3d
/// peer in [`super::rapier_patch`]): the same ramp on either engine, so that
/// speed and accuracy are measured on one footing.
#[derive(Debug, Clone)]
pub struct SteppedRun {
    /// Simulated nodes (particles).
    pub nodes: usize,
    /// Volumetric or membrane elements.
    pub elements: usize,
    pub steps: usize,
    /// Wall-clock seconds of the stepping loop alone (no set-up).
    pub seconds: f64,
    /// `(depth mm, probe force N)` at the sampled depths.
    pub samples: Vec<(f64, f64)>,
    /// Largest Newton iteration count and force residual over the steps
    /// (keyhole only; zero for an engine that does not report them).
    pub max_iterations: usize,
    pub max_residual: f64,
}

impl SteppedRun {
    pub fn steps_per_second(&self) -> f64 {
        self.steps as f64 / self.seconds.max(1e-12)
    }
}

/// Areal density of the patch (kg/mm²) for the stepped runs: tissue density
/// 1.05 g/cm³ times a 0.5 mm thick capsule layer.
pub const STEPPED_AREAL_DENSITY: f64 = 1.05e-6 * 0.5;

/// The ramp of a stepped run: the probe goes from 0 to `max_depth` in
/// `steps` equal increments of `dt` (s); forces are sampled at the steps
/// whose depth is in `sample_depths`.
#[derive(Debug, Clone)]
pub struct Ramp {
    pub dt: f64,
    pub steps: usize,
    pub max_depth: f64,
    pub sample_depths: Vec<f64>,
}

impl Ramp {
    /// Probe depth after step `s` (1-based).
    pub fn depth(&self, s: usize) -> f64 {
        self.max_depth * s as f64 / self.steps as f64
    }

    /// Whether the depth after step `s` is a sample depth (within round-off).
    pub fn samples_at(&self, s: usize) -> bool {
        let d = self.depth(s);
        let tol = 1e-9 * self.max_depth.max(1.0);
        self.sample_depths.iter().any(|&t| (t - d).abs() < tol)
    }
}

/// The clamped annulus of the stepped runs with its probe ring stuck: the
/// mesh, which nodes are prescribed (probe ring and rim), the probe ring's
/// nodes, and lumped masses from [`STEPPED_AREAL_DENSITY`].
pub(crate) struct StuckPatch {
    pub mesh: TriMesh,
    pub fixed: Vec<bool>,
    pub probe: Vec<usize>,
    pub mass: Vec<f64>,
}

/// Builds the [`StuckPatch`] shared by [`indent_stepped`] and the hold scenario.
pub(crate) fn stuck_patch(geometry: Geometry, resolution: usize) -> StuckPatch {
    let (a, big_a) = (geometry.probe_radius, geometry.clamp_radius);
    let (mesh, ring) = annulus(a, big_a, resolution);
    let last_ring = *ring.iter().max().unwrap_or(&0);
    let fixed: Vec<bool> = ring.iter().map(|&r| r == 0 || r == last_ring).collect();
    let probe: Vec<usize> = (0..ring.len()).filter(|&n| ring[n] == 0).collect();
    let mut mass = vec![0.0; mesh.vertices.len()];
    for t in &mesh.triangles {
        let [p, q, r] = t.map(|n| mesh.vertices[n]);
        let area = 0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])).abs();
        for &n in t {
            mass[n] += STEPPED_AREAL_DENSITY * area / 3.0;
        }
    }
    StuckPatch { mesh, fixed, probe, mass }
}

/// The clamped patch with the probe stuck to the membrane (as
/// [`indent_stuck`]) but stepped in time by backward Euler
/// ([`TissueSystem::step`]) at the ramp's `dt`, each step converged to
/// `force_tol` (N): the real-time engine on the seed's rig. Lumped masses
/// from [`STEPPED_AREAL_DENSITY`]; mass-proportional damping 5 /s. The
/// force is the elastic reaction on the stuck ring.
pub fn indent_stepped<L: MembraneLaw + ?Sized>(
    law: &L,
    geometry: Geometry,
    resolution: usize,
    ramp: &Ramp,
    force_tol: f64,
) -> Result<SteppedRun, EngineError> {
    let StuckPatch { mesh, fixed, probe, mass } = stuck_patch(geometry, resolution);
    let mut system = TissueSystem::new(&fixed, vec![Box::new(Capsule::new(law, &mesh)?)])?;
    let opts = NewtonOptions { force_tol, max_iterations: 40 };
    let mut x = mesh.vertices.clone();
    let mut v = vec![[0.0; 3]; x.len()];
    let mut grad = vec![[0.0; 3]; x.len()];
    let mut samples = vec![];
    let (mut max_iterations, mut max_residual) = (0, 0.0f64);
    let started = std::time::Instant::now();
    let mut sampling = std::time::Duration::ZERO;
    for s in 1..=ramp.steps {
        let d = ramp.depth(s);
        for &n in &probe {
            x[n][2] = d;
        }
        let r = system.step(&mut x, &mut v, &mass, ramp.dt, [0.0; 3], 5.0, opts)?;
        max_iterations = max_iterations.max(r.iterations);
        max_residual = max_residual.max(r.residual);
        if ramp.samples_at(s) {
            let t = std::time::Instant::now();
            system.energy_and_forces(&x, &mut grad)?;
            samples.push((d, probe.iter().map(|&n| grad[n][2]).sum()));
            sampling += t.elapsed();
        }
    }
    let seconds = (started.elapsed() - sampling).as_secs_f64();
    Ok(SteppedRun {
        nodes: mesh.vertices.len(),
        elements: mesh.triangles.len(),
        steps: ramp.steps,
        seconds,
        samples,
        max_iterations,
        max_residual,
    })
}
