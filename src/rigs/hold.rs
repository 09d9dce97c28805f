//! Indentation with a hold on the engine: the clamped patch of
//! [`super::patch`] with the probe stuck to the membrane, driven on a ramp to
//! a hold depth and held there, stepped by backward Euler with the capsule
//! made quasi-linearly viscoelastic ([`crate::engine::viscous`]). This is the
//! scenario that shows a preset's `[viscoelastic]` terms (written by
//! `keyhole diagnose`) acting in the real-time engine: during the hold the
//! probe force relaxes as the diagnosed `G(t)`. A preset's
//! `[preconditioning]` enters through the law of the loading cycle
//! ([`crate::io::preset::Preset::law_for_cycle`]).

use super::patch::{stuck_patch, StuckPatch};
use crate::engine::capsule::Capsule;
use crate::engine::solver::{EngineError, NewtonOptions, TissueSystem};
use crate::engine::viscous::{Prony, Viscous};
use crate::mechanics::material::MembraneLaw;
use crate::mechanics::membrane::Geometry;

/// Load–hold protocol: the probe goes linearly from 0 to `depth` (mm) in
/// `ramp_s`, then stays for `hold_s`, in steps of about `dt` (s; the ramp and
/// the hold each get a whole number of equal steps).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldProtocol {
    pub depth: f64,
    pub ramp_s: f64,
    pub hold_s: f64,
    pub dt: f64,
}

/// One step of a hold run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldSample {
    pub time: f64,
    pub depth: f64,
    /// Probe force (N): z-reaction of the viscoelastic capsule on the stuck ring.
    pub force: f64,
    /// The purely elastic reaction at the same configuration (N).
    pub elastic_force: f64,
}

#[derive(Debug, Clone)]
pub struct HoldRun {
    pub nodes: usize,
    pub elements: usize,
    /// From `t = 0` (undeformed) to the end of the hold, one per step.
    pub samples: Vec<HoldSample>,
    pub max_iterations: usize,
}

/// Runs `protocol` on the patch at `resolution` (nodes per ring), with the
/// capsule relaxing by `prony` (an empty series is purely elastic). Mass and
/// damping as [`super::patch::indent_stepped`]: the patch is light, so the
/// run is quasi-static up to the viscous history.
pub fn indent_hold<L: MembraneLaw + ?Sized>(
    law: &L,
    geometry: Geometry,
    resolution: usize,
    protocol: HoldProtocol,
    prony: &Prony,
    progress: Option<&dyn crate::progress::Progress>,
) -> Result<HoldRun, EngineError> {
    let HoldProtocol { depth, ramp_s, hold_s, dt } = protocol;
    let valid = depth > 0.0 && ramp_s > 0.0 && hold_s >= 0.0 && dt > 0.0;
    if !(valid && depth.is_finite() && ramp_s.is_finite() && hold_s.is_finite() && dt.is_finite()) {
        return Err(EngineError::Invalid(format!(
            "hold protocol needs depth > 0, ramp > 0, hold ≥ 0, dt > 0 (got {protocol:?})"
        )));
    }
    super::patch::check_resolution(resolution)?;
    crate::bounds::steps_at_most(
        "hold protocol (ramp + hold) / dt",
        ramp_s + hold_s,
        dt,
        crate::bounds::MAX_TIME_STEPS,
    )
    .map_err(|e| EngineError::Invalid(e.to_string()))?;
    let n_ramp = (ramp_s / dt).round().max(1.0) as usize;
    let n_hold = (hold_s / dt).round() as usize;
    let (dt_ramp, dt_hold) = (ramp_s / n_ramp as f64, if n_hold > 0 { hold_s / n_hold as f64 } else { dt });
    if n_hold > 0 && (dt_hold - dt_ramp).abs() > 1e-9 * dt_ramp {
        // The wrapper's history factors are for one step length.
        return Err(EngineError::Invalid(format!(
            "ramp {ramp_s} s and hold {hold_s} s must both be whole multiples of dt = {dt} s"
        )));
    }
    let big_a = geometry.clamp_radius;
    let StuckPatch { mesh, fixed, probe, mass } = stuck_patch(geometry, resolution);
    let mut x = mesh.vertices.clone();
    let field = Viscous::new(Capsule::new(law, &mesh)?, prony.clone(), dt_ramp, &x)?;
    let mut system = TissueSystem::new(&fixed, vec![Box::new(&field)])?;
    let opts = NewtonOptions { force_tol: 1e-9 * law.modulus() * big_a, max_iterations: 60 };
    let mut v = vec![[0.0; 3]; x.len()];
    let mut grad = vec![[0.0; 3]; x.len()];
    let mut samples = vec![HoldSample { time: 0.0, depth: 0.0, force: 0.0, elastic_force: 0.0 }];
    let mut max_iterations = 0;
    for s in 1..=n_ramp + n_hold {
        let d = depth * (s as f64 / n_ramp as f64).min(1.0);
        // (TissueSystem::step warm-starts the free nodes from x + h·v.)
        for &n in &probe {
            x[n][2] = d;
        }
        let r = system.step(&mut x, &mut v, &mass, dt_ramp, [0.0; 3], 5.0, opts)?;
        max_iterations = max_iterations.max(r.iterations);
        system.energy_and_forces(&x, &mut grad)?;
        let force = probe.iter().map(|&n| grad[n][2]).sum();
        let elastic = field.elastic_gradient(&x)?;
        let elastic_force = probe.iter().map(|&n| elastic[n][2]).sum();
        field.commit_step(&x)?;
        samples.push(HoldSample { time: s as f64 * dt_ramp, depth: d, force, elastic_force });
        if let Some(p) = progress {
            p.advance(1);
        }
    }
    Ok(HoldRun { nodes: mesh.vertices.len(), elements: mesh.triangles.len(), samples, max_iterations })
}
