//! Abusive instruments on the default spleen (issue 14): 10,000 engine steps
//! at dt = 2 ms under random trajectories — 20 mm plunges in one step, tips
//! starting inside the organ, both instruments at one point, grasp and
//! release every step, jaws closing on nothing — checking after every step
//! that nothing is NaN and no tetrahedron is inverted, and at the end that
//! the organ returns to rest once everything is withdrawn and released.
//!
//! `cargo run --release --example soak [-- STEPS [SEED]]` prints its figures;
//! `tests/soak.rs` runs a shortened version in `cargo test`.

use glam::DVec3;
use keyhole::engine::interior::Demiray3d;
use keyhole::math::tet_volume_of;
use keyhole::mechanics::material::FungDemiray;
use keyhole::sim::instrument::{Grasper, Instrument, TipShape, TrocarPose};
use keyhole::sim::spleen::{Attachment, OrganBody, SceneSetup, Simulation};
use rand::{Rng, SeedableRng};

/// What a soak saw.
#[derive(Debug, Default, Clone)]
pub struct SoakFigures {
    pub steps: usize,
    /// Steps whose solve failed (reported by the engine as an error, the
    /// tissue left where it was): a refusal, not a panic.
    pub failed_steps: usize,
    pub non_finite_states: usize,
    pub inverted_tets: usize,
    pub smallest_volume_ratio: f64,
    pub plunges: usize,
    pub grasps: usize,
    pub caught_nothing: usize,
    pub largest_tip_force_n: f64,
    /// Largest node distance from rest (mm) after withdrawal, release and settling.
    pub rest_error_mm: f64,
    pub seconds: f64,
}

/// Abusive steps between two progress lines on stderr.
const PROGRESS_EVERY: usize = 250;

/// Runs `steps` abusive steps, then `settle` quiet steps with everything
/// withdrawn and released, from `seed`; panics only if the engine does.
/// Every [`PROGRESS_EVERY`] steps it prints where it is on stderr.
pub fn soak(steps: usize, settle: usize, seed: u64) -> SoakFigures {
    let started = std::time::Instant::now();
    let organ = OrganBody::default_spleen(Attachment::default()).expect("default spleen");
    let rest = organ.tets.vertices.clone();
    let tets = organ.tets.tets.clone();
    let rest_volume: Vec<f64> = tets.iter().map(|&t| tet_volume_of(&rest, t)).collect();
    let top = organ.top_node_near(0.0, 0.0, f64::INFINITY).expect("a top node");
    let p = DVec3::from_array(rest[top]);
    let (lo, hi) = rest.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(l, h), v| {
        let v = DVec3::from_array(*v);
        (l.min(v), h.max(v))
    });
    let away = TrocarPose::above(p, -60.0);
    // Both tips start inside the organ.
    let inside = TrocarPose::above(p, 8.0);
    let probe = Instrument { shape: TipShape::BallProbe { radius: 5.0 }, pose: inside };
    let second = Instrument { shape: TipShape::FlatProbe { radius: 2.5 }, pose: inside };
    let capsule = FungDemiray::new(0.174839, 2.68764).expect("cap1 law");
    let mut sim = Simulation::new(
        organ,
        &capsule,
        Demiray3d::spleen_default(),
        SceneSetup::elastic(Attachment::default(), vec![probe, second], false),
    )
    .expect("scene");
    sim.damping = 20.0;
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut f = SoakFigures { smallest_volume_ratio: f64::INFINITY, ..Default::default() };
    let random_point = |rng: &mut rand::rngs::StdRng| {
        DVec3::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y), rng.random_range(lo.z..hi.z + 10.0))
    };
    let mut depth = [8.0f64, 8.0];
    let mut site = [p, p];
    for s in 0..steps {
        for i in 0..2 {
            match rng.random_range(0..10) {
                // A 20 mm plunge in one step.
                0 => {
                    depth[i] += 20.0;
                    f.plunges += 1;
                }
                // Jump back out.
                1 => depth[i] = -20.0,
                // A new site anywhere over the organ.
                2 => site[i] = random_point(&mut rng),
                // Both instruments at one point.
                3 => {
                    site[i] = site[1 - i];
                    depth[i] = depth[1 - i];
                }
                _ => depth[i] += rng.random_range(-2.0..2.0),
            }
            depth[i] = depth[i].clamp(-30.0, 30.0);
            let mut pose = TrocarPose::above(DVec3::new(site[i].x, site[i].y, p.z), depth[i]);
            pose.jaw = rng.random_range(0.0..0.6);
            sim.set_instrument_pose(i, pose);
        }
        // Grasp or release every step; jaws often close on nothing.
        if s % 2 == 0 {
            let mut g =
                Grasper::laparoscopic(if rng.random_bool(0.3) { away } else { TrocarPose::above(site[0], 0.0) });
            g.holding_limit = rng.random_range(0.1..10.0);
            let caught = sim.grasp(&g);
            f.grasps += 1;
            if caught == 0 {
                f.caught_nothing += 1;
            }
        } else {
            sim.release();
        }
        match sim.step() {
            Ok(r) => {
                for reaction in &r.reactions {
                    f.largest_tip_force_n = f.largest_tip_force_n.max(reaction.force.length());
                }
            }
            Err(_) => f.failed_steps += 1,
        }
        f.steps += 1;
        if sim.x.iter().chain(&sim.v).flatten().any(|c| !c.is_finite()) {
            f.non_finite_states += 1;
        }
        for (t, v0) in tets.iter().zip(&rest_volume) {
            let r = tet_volume_of(&sim.x, *t) / v0;
            f.smallest_volume_ratio = f.smallest_volume_ratio.min(r);
            if r <= 0.0 {
                f.inverted_tets += 1;
            }
        }
        // A long soak (hours: each 20 mm plunge retries its sub-steps) says
        // where it is, with the figures so far.
        if (s + 1) % PROGRESS_EVERY == 0 && s + 1 < steps {
            let elapsed = started.elapsed().as_secs_f64();
            eprintln!(
                "soak: step {}/{steps}, {elapsed:.0} s, about {:.0} s left; failed {}, non-finite {}, inverted {}, smallest volume {:.4}",
                s + 1,
                elapsed / (s + 1) as f64 * (steps - s - 1) as f64,
                f.failed_steps,
                f.non_finite_states,
                f.inverted_tets,
                f.smallest_volume_ratio
            );
        }
    }
    // Withdraw, release and let it settle.
    sim.release();
    sim.set_instrument_pose(0, away);
    sim.set_instrument_pose(1, away);
    for _ in 0..settle {
        if sim.step().is_err() {
            f.failed_steps += 1;
        }
    }
    f.rest_error_mm =
        sim.x.iter().zip(&rest).flat_map(|(a, b)| (0..3).map(move |i| (a[i] - b[i]).abs())).fold(0.0, f64::max);
    f.seconds = started.elapsed().as_secs_f64();
    f
}

#[allow(dead_code)]
fn main() {
    let mut args = std::env::args().skip(1);
    let steps: usize = args.next().map(|s| s.parse().expect("STEPS")).unwrap_or(10_000);
    let seed: u64 = args.next().map(|s| s.parse().expect("SEED")).unwrap_or(1);
    let f = soak(steps, 2000, seed);
    println!("soak of the default spleen, {} steps at dt = 2 ms, seed {seed}", f.steps);
    println!("  plunges of 20 mm in one step: {}", f.plunges);
    println!("  grasps: {} ({} on nothing), a release every other step", f.grasps, f.caught_nothing);
    println!("  failed steps (reported, tissue kept): {}", f.failed_steps);
    println!("  non-finite states: {}", f.non_finite_states);
    println!("  inverted tetrahedra (step × tet): {}", f.inverted_tets);
    println!("  smallest tetrahedron volume / rest volume: {:.4}", f.smallest_volume_ratio);
    println!("  largest tip force: {:.3} N", f.largest_tip_force_n);
    println!("  back at rest 4 s after release: max node distance {:.4} mm", f.rest_error_mm);
    println!("  wall time {:.1} s", f.seconds);
}
