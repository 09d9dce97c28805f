//! The simulator's organ — the surface-graded default spleen with contact on
//! the capsule's nodes and edge midpoints, as `SceneConfig::default()`
//! builds it — holds a 10 mm ball probe out of the organ when the ball is
//! pressed 16 mm in, straight down and 30° off vertical, stepped in time at
//! the runtime's dt, damping and Newton settings.

use glam::DVec3;
use keyhole::sim::instrument::{Instrument, TrocarPose};
use keyhole::sim::organ_source::MeshKind;
use keyhole::sim::runtime::SceneConfig;
use keyhole::sim::spleen::{encloses, ContactSampling, OrganBody, SceneSetup, Simulation};

/// Presses the probe `depth_mm` past the organ's top along a shaft tilted
/// `tilt_deg` from vertical at 40 mm/s in the stepped scene of `config`
/// (its dt, damping, Newton options, cavity), and returns, for every
/// millimetre reached, whether the point 1 mm behind the tip along the
/// shaft was inside the deformed capsule (after the press pauses there
/// for `hold` steps), with the force along the shaft.
fn press(config: &SceneConfig, tilt_deg: f64, depth_mm: usize, hold: usize) -> Vec<(usize, bool, f64)> {
    let organ: OrganBody = config.build_organ().unwrap();
    let law = config.preset.law().unwrap();
    let interior = config.preset.interior().unwrap();
    let top = DVec3::from_array(organ.tets.vertices[organ.top_node_near(0.0, 0.0, 8.0).unwrap()]);
    let direction = DVec3::new(tilt_deg.to_radians().sin(), 0.0, -tilt_deg.to_radians().cos());
    let pose = |depth: f64| TrocarPose {
        pivot: top - direction * 100.0,
        direction,
        insertion: 100.0 + depth,
        ..TrocarPose::above(top, 0.0)
    };
    let probe = Instrument { shape: config.probe, pose: pose(-1.0) };
    let boundary = organ.tets.boundary.clone();
    let mut sim =
        Simulation::new(organ, &law, interior, SceneSetup::elastic(config.attachment, vec![probe], config.cavity))
            .unwrap();
    sim.dt = config.dt;
    sim.damping = config.damping;
    sim.newton = config.newton;
    let speed = 40.0; // mm/s
    let mut depth = -1.0;
    let mut out = vec![];
    for mm in 1..=depth_mm {
        while depth < mm as f64 {
            depth = (depth + speed * sim.dt).min(mm as f64);
            sim.set_instrument_pose(0, pose(depth));
            sim.step().unwrap();
        }
        let mut force = 0.0;
        for _ in 0..hold {
            force = -sim.step().unwrap().reactions[0].force.dot(direction);
        }
        // 1 mm behind the tip: penalty contact lets the tip itself sink a
        // fraction of a millimetre into the capsule.
        let behind_tip = pose(depth).tip() - direction;
        out.push((mm, encloses(&sim.x, &boundary, behind_tip), force));
    }
    out
}

fn assert_held(config: &SceneConfig, tilt_deg: f64) {
    let run = press(config, tilt_deg, 16, 10);
    let mut last = 0.0;
    for &(mm, inside, force) in &run {
        eprintln!("tilt {tilt_deg}°: {mm} mm, force {force:.3} N, inside {inside}");
        assert!(!inside, "tilt {tilt_deg}°: at {mm} mm the probe is inside the organ");
        assert!(force.is_finite() && force > last, "tilt {tilt_deg}°: force {force} N at {mm} mm after {last} N");
        last = force;
    }
}

/// The default scene's mesh is the graded one with edge contact (what the
/// two presses below rely on).
#[test]
fn the_runtime_default_is_the_graded_spleen_with_edge_contact() {
    let config = SceneConfig::default();
    assert_eq!(config.organ.mesh, MeshKind::Graded);
    assert_eq!(config.contact_sampling, ContactSampling::Edges);
    let organ = config.build_organ().unwrap();
    assert_eq!(organ.surface_nodes.len(), 1002);
    assert_eq!(organ.tets.tets.len(), 4000);
    assert_eq!(organ.contact_points().len(), 1002 + 3000);
}

#[test]
fn a_ball_pressed_16_mm_straight_down_stays_outside_the_graded_capsule() {
    assert_held(&SceneConfig::default(), 0.0);
}

#[test]
fn a_ball_pressed_16_mm_30_degrees_off_vertical_stays_outside_the_graded_capsule() {
    assert_held(&SceneConfig::default(), 30.0);
}

/// At the step ladder's top rung (the longest step the runtime takes to
/// keep real time on a slow machine, 8 ms) the ball still stays out at
/// every millimetre, and after a 0.08 s pause at each millimetre the force
/// is the configured step's: the quasi-static response does not depend on
/// the step (backward Euler only damps the motion more).
#[test]
fn at_the_longest_step_the_press_is_the_same() {
    let base = SceneConfig::default();
    let long = SceneConfig { dt: base.max_dt, ..SceneConfig::default() };
    assert!(long.dt >= 4.0 * base.dt);
    let hold = |c: &SceneConfig| (0.08 / c.dt).round() as usize;
    let (short_run, long_run) = (press(&base, 0.0, 16, hold(&base)), press(&long, 0.0, 16, hold(&long)));
    for (a, b) in short_run.iter().zip(&long_run) {
        eprintln!("{} mm: {:.4} N at {} ms, {:.4} N at {} ms", a.0, a.2, base.dt * 1e3, b.2, long.dt * 1e3);
        assert!(!b.1, "at {} mm the probe is inside the organ at the {} ms step", b.0, long.dt * 1e3);
        assert!((a.2 - b.2).abs() <= 0.03 * a.2.max(0.05), "{} mm: {} N vs {} N", a.0, a.2, b.2);
    }
}

/// What the edge points are for: with contact on the capsule nodes alone,
/// run with `cargo test --test graded_contact -- --ignored` to see the ball
/// go through (kept as a demonstration, not a requirement).
#[test]
#[ignore]
fn with_node_contact_alone_the_ball_goes_through() {
    let config = SceneConfig { contact_sampling: ContactSampling::Nodes, ..SceneConfig::default() };
    let run = press(&config, 0.0, 16, 10);
    for (mm, inside, force) in &run {
        eprintln!("nodes only: {mm} mm, force {force:.3} N, inside {inside}");
    }
    assert!(run.iter().any(|r| r.1), "node contact held at 16 mm too");
}
