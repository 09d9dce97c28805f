//! The engine's real-time step allocates nothing once warm.
//!
//! The simulator's physics thread steps the spleen 500 times a second; an
//! allocation there is a lock in the allocator and a latency spike. This
//! test binary installs a counting global allocator and steps the default
//! spleen scene — a probe pressing and moving, with friction and the
//! cavity's surroundings, then a grasp held and lifted — and checks that no
//! tissue step after the warm-up allocates, on one thread and with the
//! element loops spread over two (`tissue::workers`), and in the
//! simulator's own configuration (edge-midpoint contact, a relaxing
//! capsule). rapier3d's pipeline
//! step, which only moves the kinematic instrument bodies, is left out of
//! the count: it allocates inside rapier.
//!
//! (One test function only: the counter is global, and a second test
//! running on another thread would be counted too.)

mod common;

use glam::DVec3;
use keyhole::engine::interior::Demiray3d;
use keyhole::engine::viscous::Prony;
use keyhole::mechanics::material::FungDemiray;
use keyhole::sim::instrument::{Grasper, Instrument, TipShape, TrocarPose};
use keyhole::sim::spleen::{Attachment, ContactSampling, OrganBody, SceneSetup, Simulation, StepReport};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made while `f` runs.
fn count<T>(f: impl FnOnce() -> T) -> (usize, T) {
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    let out = f();
    COUNTING.store(false, Ordering::SeqCst);
    (ALLOCATIONS.load(Ordering::SeqCst), out)
}

/// One step of `sim`: rapier's pipeline step uncounted, then the tissue
/// step counted; returns the tissue step's allocations.
fn step(sim: &mut Simulation, report: &mut StepReport) -> usize {
    sim.world.step(sim.dt);
    let (n, result) = count(|| sim.step_tissue_into(report));
    result.unwrap();
    n
}

/// The bundled spleen with a ball probe above its top and the cavity, after
/// `warm` steps of the probe pressing in (factorisation, contact, friction
/// and report buffers all made).
fn scene(law: &FungDemiray) -> (Simulation<'_>, impl Fn(f64) -> TrocarPose) {
    scene_with(law, ContactSampling::Nodes, None)
}

/// [`scene`] with the capsule touched at `sampling`'s points and, if
/// given, relaxing by `relaxation` (the simulator's edge-midpoint contact
/// and a preset's `[viscoelastic]` table).
fn scene_with(
    law: &FungDemiray,
    sampling: ContactSampling,
    relaxation: Option<Prony>,
) -> (Simulation<'_>, impl Fn(f64) -> TrocarPose) {
    let organ = OrganBody::default_spleen(Attachment::default()).unwrap().with_contact_sampling(sampling);
    let top = organ.top_node_near(0.0, 0.0, 8.0).unwrap();
    let p = DVec3::from_array(organ.tets.vertices[top]);
    let pose = move |depth: f64| TrocarPose::above(p, depth);
    let probe = Instrument { shape: TipShape::BallProbe { radius: 10.0 }, pose: pose(0.0) };
    let sim = Simulation::new(
        organ,
        law,
        Demiray3d::spleen_default(),
        SceneSetup { relaxation, ..SceneSetup::elastic(Attachment::default(), vec![probe], true) },
    )
    .unwrap();
    (sim, pose)
}

/// Steps `n` times with the probe oscillating 2 ± 1.5 mm deep and drifting
/// sideways (new contacts, friction sticking and slipping); returns the
/// tissue steps' allocations.
fn press(
    sim: &mut Simulation,
    pose: &impl Fn(f64) -> TrocarPose,
    report: &mut StepReport,
    from: usize,
    n: usize,
) -> usize {
    let mut allocations = 0;
    for s in from..from + n {
        let t = s as f64 * sim.dt;
        let mut p = pose(2.0 + 1.5 * (2.0 * std::f64::consts::PI * t).sin());
        p.pivot.x += 3.0 * t;
        sim.set_instrument_pose(0, p);
        allocations += step(sim, report);
        assert!(report.solve.residual <= sim.newton.force_tol);
    }
    allocations
}

#[test]
fn a_warm_step_does_not_allocate() {
    let law = common::cap1_law();

    keyhole::engine::workers::set_threads(1);
    {
        let (mut sim, pose) = scene(&law);
        let mut report = StepReport::default();
        press(&mut sim, &pose, &mut report, 0, 30);
        let n = press(&mut sim, &pose, &mut report, 30, 60);
        assert!(report.reactions[0].contacts > 0, "the probe must be in contact");
        assert!(sim.friction_engaged() > 0, "friction must be engaged");
        assert_eq!(n, 0, "60 warm probe steps on one thread allocated {n} times");

        // Withdraw the probe, grasp the top of the capsule and lift: the
        // grasp field's targets are computed at every evaluation and must
        // not allocate either.
        sim.set_instrument_pose(0, pose(-50.0));
        let mut grasper = Grasper::laparoscopic(pose(0.0));
        grasper.reach = 5.0;
        let held = sim.grasp(&grasper);
        assert!(held > 0, "the grasper caught nothing");
        for s in 0..10 {
            sim.move_grasp(pose(-0.02 * s as f64));
            step(&mut sim, &mut report);
        }
        let mut n = 0;
        for s in 10..30 {
            sim.move_grasp(pose(-0.02 * s as f64));
            n += step(&mut sim, &mut report);
        }
        eprintln!("grasp force {:?}, held {held}", report.grasp_force);
        assert!(report.grasp_force.length() > 1e-3 && !report.slipped, "the grasp must hold: {:?}", report.grasp_force);
        assert_eq!(n, 0, "20 warm grasp-and-lift steps allocated {n} times");
    }

    // The element loops spread over the engine's helper threads.
    keyhole::engine::workers::set_threads(2);
    {
        let (mut sim, pose) = scene(&law);
        let mut report = StepReport::default();
        press(&mut sim, &pose, &mut report, 0, 30);
        let n = press(&mut sim, &pose, &mut report, 30, 60);
        assert_eq!(n, 0, "60 warm probe steps on two threads allocated {n} times");
    }
    keyhole::engine::workers::set_threads(1);

    // The simulator's own configuration: contact at the capsule's nodes and
    // edge midpoints, and a relaxing (quasi-linear viscoelastic) capsule
    // whose history advances every step.
    {
        let prony = Prony::new(vec![0.3, 0.1], vec![0.5, 5.0]).unwrap();
        let (mut sim, pose) = scene_with(&law, ContactSampling::Edges, Some(prony));
        let mut report = StepReport::default();
        press(&mut sim, &pose, &mut report, 0, 30);
        let n = press(&mut sim, &pose, &mut report, 30, 60);
        assert!(report.reactions[0].contacts > 0, "the probe must be in contact");
        assert_eq!(n, 0, "60 warm probe steps with edge contact and relaxation allocated {n} times");
    }
}
