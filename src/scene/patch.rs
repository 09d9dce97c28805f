//! The seed's rig on the finite-element engine: a flat circular capsule patch
//! clamped at radius `A`, indented quasi-statically by a flat probe of radius
//! `a` to which the membrane sticks (boundary conditions (4.2)–(4.3) of seed
//! 000). The probe force is the reaction `dE/dd` on the stuck nodes. With
//! stuck contact only the annulus `a ≤ R ≤ A` deforms (the disc under the
//! probe moves rigidly and stores no energy), so only the annulus is meshed.

use crate::instrument::{instrument_set, Contact, Instrument, TipShape, TrocarPose};
use crate::material::MembraneLaw;
use crate::membrane::Geometry;
use crate::tissue::capsule::Capsule;
use crate::tissue::mesh::{annulus, disc, TriMesh};
use crate::tissue::solver::{EngineError, NewtonOptions, System};
use glam::DVec3;

/// Default mesh resolution: nodes around each ring (64 → 25 rings, 1,600 nodes).
pub const DEFAULT_RESOLUTION: usize = 64;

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
) -> Result<PatchRun, EngineError> {
    let (a, big_a) = (geometry.probe_radius, geometry.clamp_radius);
    let (mesh, ring) = annulus(a, big_a, resolution);
    let last_ring = *ring.iter().max().unwrap_or(&0);
    let fixed: Vec<bool> = ring.iter().map(|&r| r == 0 || r == last_ring).collect();
    let probe: Vec<usize> = (0..ring.len()).filter(|&n| ring[n] == 0).collect();
    let capsule = Capsule::new(law, &mesh)?;
    let mut system = System::new(&fixed, vec![Box::new(capsule)])?;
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
) -> Result<PatchRun, EngineError> {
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
        let contact = Contact { instruments: instrument_set(vec![probe_at(d)]), nodes: nodes.clone(), stiffness };
        let mut system = System::new(&fixed, vec![Box::new(capsule), Box::new(contact)])?;
        let report = system.equilibrate(&mut x, opts)?;
        let contact = Contact { instruments: instrument_set(vec![probe_at(d)]), nodes: nodes.clone(), stiffness };
        let force = -contact.reactions(&x)[0].force.z;
        out.push(PatchPoint { depth: d, force, newton_iterations: report.iterations, residual: report.residual });
        prev_depth = Some(d);
    }
    let _ = probe_ring;
    Ok(PatchRun { points: out, mesh, profiles: vec![] })
}
