//! The spleen scene: the bundled organ probed at several sites.

mod common;

use common::{ball_probe, cap1_law, cap2_law, coarse_spleen, stepped};
use glam::DVec3;
use keyhole::engine::interior::Demiray3d;
use keyhole::sim::instrument::{Instrument, TipShape, TrocarPose};
use keyhole::sim::spleen::{probe_static, Attachment, OrganBody};

/// The largest coordinate offset of `x` from `rest` (mm).
fn max_offset(x: &[[f64; 3]], rest: &[[f64; 3]]) -> f64 {
    x.iter().zip(rest).flat_map(|(a, b)| (0..3).map(move |i| (a[i] - b[i]).abs())).fold(0.0, f64::max)
}

#[test]
fn probing_the_bundled_spleen_is_monotone_and_elastic() {
    let started = std::time::Instant::now();
    let organ = OrganBody::bundled_spleen(4, 6.0, Attachment::default()).unwrap();
    let n = organ.tets.vertices.len();
    eprintln!(
        "spleen: {n} nodes, {} tets, {} capsule triangles, {} attached nodes",
        organ.tets.tets.len(),
        organ.tets.boundary.len(),
        organ.attached.len()
    );
    assert!(!organ.attached.is_empty());
    let capsule = cap1_law();
    let interior = Demiray3d::spleen_default();
    let rest = organ.tets.vertices.clone();
    for site_x in [-30.0, 0.0, 30.0] {
        // The highest capsule node near x = site_x is where the probe lands.
        let top = organ.top_node_near(site_x, 0.0, 8.0).unwrap();
        let p = DVec3::from_array(rest[top]);
        let mut x = rest.clone();
        let mut last_force = 0.0;
        for depth in [1.0, 2.0, 3.0, 4.0, 5.0, 6.0] {
            let probe = ball_probe(TrocarPose::above(p, depth));
            let (report, reactions) =
                probe_static(&organ, &capsule, interior, Attachment::default(), vec![probe], &mut x).unwrap();
            assert!(x.iter().flatten().all(|v| v.is_finite()));
            let force = reactions[0].force.z;
            eprintln!(
                "site x = {site_x:5.1}: depth {depth} mm: force {force:.4} N, {} contacts, {} Newton iterations",
                reactions[0].contacts, report.iterations
            );
            assert!(force > last_force, "force not monotone: {force} after {last_force}");
            last_force = force;
        }
        // Release: the organ returns to rest.
        let (_, reactions) = probe_static(&organ, &capsule, interior, Attachment::default(), vec![], &mut x).unwrap();
        assert!(reactions.is_empty());
        let back = max_offset(&x, &rest);
        assert!(back < 1e-3, "did not return to rest: {back} mm");
    }
    eprintln!("took {:.1} s", started.elapsed().as_secs_f64());
}

/// The simulator's coarse spleen (8 mm lattice, 297 capsule nodes) holds
/// the 10 mm ball probe past the seed's deepest indentation (16 mm), pressed
/// straight down and 30° off vertical: at every millimetre the force along the
/// shaft rises and the tip is still outside the organ (winding number, 1 mm
/// behind the tip). With
/// contact on the capsule nodes alone the ball went through the net of nodes
/// from about 7 mm; the points inside the triangles hold it.
#[test]
fn a_ball_pressed_past_the_seed_depth_stays_outside_the_lattice_capsule() {
    use keyhole::sim::spleen::{encloses, press_static, ContactSampling};
    let organ = OrganBody::bundled_spleen(4, 8.0, Attachment::default())
        .unwrap()
        .with_contact_sampling(ContactSampling::Triangles);
    let capsule = cap2_law();
    let interior = Demiray3d::spleen_default();
    let top = DVec3::from_array(organ.tets.vertices[organ.top_node_near(0.0, 0.0, 8.0).unwrap()]);
    for tilt_deg in [0.0f64, 30.0] {
        let direction = DVec3::new(tilt_deg.to_radians().sin(), 0.0, -tilt_deg.to_radians().cos());
        // The shaft points at the top node; depth is along the shaft past it.
        let pose = |depth: f64| TrocarPose {
            pivot: top - direction * 100.0,
            insertion: 100.0 + depth,
            ..TrocarPose::above(top, 0.0)
        };
        let pose = |depth: f64| TrocarPose { direction, ..pose(depth) };
        let tools = |depth: f64| vec![ball_probe(pose(depth))];
        let mut x = organ.tets.vertices.clone();
        let mut last = 0.0;
        for depth in 1..=16 {
            let d = depth as f64;
            let (_, r) =
                press_static(&organ, &capsule, interior, Attachment::default(), tools, (d - 1.0, d), 1e-5, &mut x)
                    .unwrap();
            let along = -r[0].force.dot(direction);
            // 1 mm behind the tip: penalty contact lets the tip itself sink a
            // fraction of a millimetre into the capsule.
            let behind_tip = pose(d).tip() - direction;
            assert!(
                !encloses(&x, &organ.tets.boundary, behind_tip),
                "tilt {tilt_deg}°: at {d} mm the probe is inside the organ"
            );
            assert!(along > last, "tilt {tilt_deg}°: force {along} N at {d} mm after {last} N");
            last = along;
        }
        eprintln!("tilt {tilt_deg}°: {last:.2} N at 16 mm");
    }
}

#[test]
fn grasper_lifts_a_fold_and_slips_beyond_its_holding_limit() {
    use keyhole::engine::solver::NewtonOptions;
    use keyhole::sim::instrument::{instrument_set, Grasp, GraspState, Grasper};
    use keyhole::sim::spleen::{contact_stiffness, grasp_stiffness, system};
    use std::sync::{Arc, RwLock};

    let (organ, top, p) = coarse_spleen();
    let capsule = cap2_law();
    let interior = Demiray3d::spleen_default();
    let rest = organ.tets.vertices.clone();
    let pose_at = |lift: f64| TrocarPose::above(p, -lift);
    let mut grasper = Grasper::laparoscopic(pose_at(0.0));
    grasper.reach = 5.0;
    assert!(grasper.is_closed());
    let held = grasper.catch(&rest, &organ.contact_points());
    assert!(!held.is_empty(), "the closed jaws caught nothing");
    let state = Arc::new(RwLock::new(GraspState { held, pose: Some(grasper.pose) }));
    let k = contact_stiffness(&capsule);
    let mut sys = system(
        &organ,
        &capsule,
        interior,
        Attachment::default(),
        instrument_set(vec![]),
        k,
        Some(state.clone()),
        vec![],
    )
    .unwrap();
    let opts = NewtonOptions { force_tol: 1e-6, max_iterations: 200 };
    let probe = Grasp { state: state.clone(), candidates: organ.contact_points(), stiffness: grasp_stiffness(k) };
    let mut x = rest.clone();
    let mut last = 0.0;
    let mut forces = vec![];
    for lift in [2.0, 4.0, 6.0, 8.0, 10.0] {
        state.write().unwrap().pose = Some(pose_at(lift));
        sys.equilibrate(&mut x, opts).unwrap();
        let (f, n) = probe.holding_force(&x);
        eprintln!(
            "lift {lift:4.1} mm: holding force {:.4} N on {n} nodes, grasped node z − z0 = {:.3} mm",
            f.length(),
            x[top][2] - p.z
        );
        assert!(f.z < 0.0, "the tissue must pull the jaws down");
        assert!(f.length() > last, "holding force not monotone in lift");
        assert!((x[top][2] - p.z - lift).abs() < 0.05 * lift, "the fold does not follow the jaws");
        last = f.length();
        forces.push(f.length());
    }
    // A weaker grasp (limit between the 6 and 8 mm forces) slips on the way up.
    let limit = 0.5 * (forces[2] + forces[3]);
    let mut x = rest.clone();
    state.write().unwrap().held = grasper.catch(&rest, &organ.contact_points());
    let mut slipped_at = None;
    for lift in [2.0, 4.0, 6.0, 8.0, 10.0] {
        state.write().unwrap().pose = Some(pose_at(lift));
        sys.equilibrate(&mut x, opts).unwrap();
        if probe.holding_force(&x).0.length() > limit {
            state.write().unwrap().held.clear();
            slipped_at = Some(lift);
            break;
        }
    }
    assert_eq!(slipped_at, Some(8.0));
    sys.equilibrate(&mut x, opts).unwrap();
    let back = max_offset(&x, &rest);
    assert!(back < 1e-3, "did not return to rest after slipping: {back} mm");
}

/// The scene stepped in real-time steps: a probe pushed in and withdrawn and
/// a grasper lifting until the tissue slips. Every step converges, reports
/// the tip force, torque and contact set, and the organ comes back to rest.
#[test]
fn stepped_simulation_reports_forces_and_recovers() {
    use keyhole::sim::instrument::Grasper;

    let (organ, _, p) = coarse_spleen();
    let rest = organ.tets.vertices.clone();
    let pose = |depth: f64| TrocarPose::above(p, depth);
    let capsule = cap2_law();
    let mut sim = stepped(organ, &capsule, vec![ball_probe(pose(-1.0))], false);
    sim.damping = 50.0;
    // Push 4 mm in over 0.4 s, hold, withdraw.
    let mut peak = 0.0f64;
    for s in 0..600 {
        let t = s as f64 * sim.dt;
        let depth = if t < 0.4 {
            -1.0 + 5.0 * t / 0.4
        } else if t < 0.6 {
            4.0
        } else {
            (4.0 - 5.0 * (t - 0.6) / 0.4).max(-1.0)
        };
        sim.set_instrument_pose(0, pose(depth));
        let r = sim.step().unwrap();
        assert!(r.solve.residual <= sim.newton.force_tol);
        let f = r.reactions[0];
        assert!(f.force.is_finite() && f.torque.is_finite());
        assert_eq!(f.contacts, r.contact_sets[0].len());
        peak = peak.max(f.force.z);
        if depth < -0.5 {
            assert!(r.contact_sets[0].is_empty() || f.force.z < 1e-2);
        }
    }
    assert!(peak > 0.05, "the probe never pressed: peak {peak} N");
    // Grasp the top, lift until the (weak) grasp slips.
    let mut grasper = Grasper::laparoscopic(pose(0.0));
    grasper.reach = 5.0;
    grasper.holding_limit = 0.5;
    sim.set_instrument_pose(0, pose(-50.0));
    let caught = sim.grasp(&grasper);
    assert!(caught > 0);
    let mut slipped = None;
    for s in 0..1000 {
        let lift = 0.01 * s as f64;
        sim.move_grasp(pose(-lift));
        let r = sim.step().unwrap();
        if r.slipped {
            slipped = Some(lift);
            break;
        }
    }
    let lift = slipped.expect("a 0.5 N grasp must slip within a 10 mm lift");
    eprintln!("grasp of {caught} nodes slipped at {lift:.2} mm lift; time {:.2} s", sim.time());
    for _ in 0..1500 {
        sim.step().unwrap();
    }
    let back = max_offset(&sim.x, &rest);
    assert!(back < 0.05, "not back at rest after release: {back} mm");
}

/// In the abdominal cavity (rapier3d static colliders) the organ settles
/// against the kidney without passing into it, and the instrument's rapier
/// body follows its port pose.
#[test]
fn organ_rests_against_the_cavity_and_instruments_ride_rapier_bodies() {
    let (organ, _, _) = coarse_spleen();
    let rest = organ.tets.vertices.clone();
    let capsule = cap2_law();
    let pose = TrocarPose {
        pivot: DVec3::new(0.0, 0.0, 150.0),
        direction: DVec3::NEG_Z,
        insertion: 100.0,
        roll: 0.0,
        jaw: 0.0,
    };
    let probe = Instrument { shape: TipShape::BallProbe { radius: 5.0 }, pose };
    let mut sim = stepped(organ, &capsule, vec![probe], true);
    sim.damping = 50.0;
    let surroundings = sim.world.surroundings(sim.organ.surface_nodes.clone(), 1.0);
    use keyhole::engine::solver::ForceField;
    let initial = surroundings.energy(&rest).unwrap();
    assert!(initial > 0.0, "the kidney should start slightly overlapping the organ");
    for s in 0..400 {
        let moved = TrocarPose { insertion: 100.0 + 0.01 * s as f64, ..pose };
        sim.set_instrument_pose(0, moved);
        sim.step().unwrap();
    }
    // Penetration energy with unit stiffness is ½ Σ depth²: small means shallow.
    let left = surroundings.energy(&sim.x).unwrap();
    eprintln!("overlap energy (k = 1): initial {initial:.3e}, settled {left:.3e}");
    assert!(left < 0.1 * initial, "the organ stays inside the kidney");
    let tip = sim.instrument_tip(0).unwrap();
    assert!((tip - TrocarPose { insertion: 103.99, ..pose }.tip()).length() < 1e-6, "rapier tip {tip}");
}

/// A ball probe plunged 16 mm into the organ within a single 2 ms step
/// (8 m/s, 1.6 times its radius) does not pass through the capsule: the step is
/// sub-stepped and the capsule ends up pushed ahead of the ball.
#[test]
fn a_fast_plunge_does_not_tunnel_through_the_capsule() {
    let (organ, top, p) = coarse_spleen();
    let pose = |depth: f64| TrocarPose::above(p, depth);
    let capsule = cap2_law();
    let mut sim = stepped(organ, &capsule, vec![ball_probe(pose(-1.0))], false);
    sim.step().unwrap();
    sim.set_instrument_pose(0, pose(15.0));
    let r = sim.step().unwrap();
    let ball_centre = pose(15.0).tip() - DVec3::NEG_Z * 10.0;
    eprintln!(
        "after the plunge: top node z {:.2} mm, ball centre z {:.2} mm, tip force {:.3} N",
        sim.x[top][2], ball_centre.z, r.reactions[0].force.z
    );
    assert!(sim.x[top][2] < ball_centre.z, "the capsule node passed through the ball");
    let node = DVec3::new(sim.x[top][0], sim.x[top][1], sim.x[top][2]);
    let gap = (node - ball_centre).length() - 10.0;
    eprintln!("top node: distance to the ball surface {gap:.3} mm (negative = penetration)");
    // Penalty contact penetrates by force / stiffness: an 8 m/s plunge
    // needs tens of newtons, so a couple of millimetres, never a pass-through.
    assert!(gap > -2.5, "the capsule node sits {gap} mm inside the ball");
    assert!(r.reactions[0].force.z > 0.0);
}

/// Parallel element loops sum in fixed chunks: two runs are bit-for-bit equal.
#[test]
fn stepping_is_reproducible_bit_for_bit() {
    let run = || {
        let (organ, _, p) = coarse_spleen();
        let pose = |depth: f64| TrocarPose::above(p, depth);
        let capsule = cap2_law();
        let mut sim = stepped(organ, &capsule, vec![ball_probe(pose(0.0))], false);
        for s in 0..60 {
            sim.set_instrument_pose(0, pose(0.05 * s as f64));
            sim.step().unwrap();
        }
        sim.x
    };
    assert_eq!(run(), run());
}

/// The default scene's organ (surface-graded mesh) is the size the speed
/// target names, and in the stepped scene a probe pressed in and dragged
/// sideways drags the capsule with it by friction: the tangential reaction
/// opposes the drag, the friction is engaged on the contact nodes, and the
/// tangential force stays near the Coulomb limit μ·(normal force) (the ball's
/// own inclined normals add a little to it).
#[test]
fn default_spleen_is_graded_and_a_dragged_probe_feels_friction() {
    use keyhole::sim::instrument::TISSUE_FRICTION;

    let organ = OrganBody::default_spleen(Attachment::default()).unwrap();
    assert!(organ.surface_nodes.len() >= 1000, "{} capsule nodes", organ.surface_nodes.len());
    assert!(organ.tets.tets.len() >= 2000, "{} tets", organ.tets.tets.len());
    let rest = organ.tets.vertices.clone();
    let top = organ.top_node_near(0.0, 0.0, 8.0).unwrap();
    let p = DVec3::from_array(rest[top]);
    let pose = |depth: f64, shift: f64| TrocarPose::above(p + DVec3::X * shift, depth);
    let capsule = cap1_law();
    let mut sim = stepped(organ, &capsule, vec![ball_probe(pose(-0.5, 0.0))], false);
    sim.damping = 20.0;
    // Press 3 mm in over 0.1 s, then drag 4 mm along +x over 0.2 s.
    let mut worst_ratio = 0.0f64;
    let mut drag = 0.0f64;
    let mut end_drag_ratio = 0.0;
    for s in 1..=150 {
        let t = s as f64 * sim.dt;
        let depth = (-0.5 + 3.5 * t / 0.1).min(3.0);
        let shift = if t > 0.1 { (4.0 * (t - 0.1) / 0.2).min(4.0) } else { 0.0 };
        sim.set_instrument_pose(0, pose(depth, shift));
        let r = sim.step().unwrap();
        let f = r.reactions[0].force;
        assert!(f.is_finite() && sim.x.iter().flatten().all(|v| v.is_finite()));
        if t > 0.15 && t <= 0.3 {
            // The tissue resists the drag: the tool is pulled back (−x).
            drag = drag.min(f.x);
            assert!(sim.friction_engaged() > 0, "no node stuck to the probe at t = {t}");
            let tangential = f.x.hypot(f.y);
            worst_ratio = worst_ratio.max(tangential / f.z.abs().max(1e-12));
            end_drag_ratio = -f.x / f.z.abs().max(1e-12);
        }
    }
    eprintln!(
        "drag {drag:.4} N, worst tangential/normal {worst_ratio:.3}, at the end of the drag −fx/fz {end_drag_ratio:.3}, \
         {} engaged",
        sim.friction_engaged()
    );
    assert!(drag < -1e-3, "no friction drag: {drag} N");
    // From below: at the end of the 4 mm drag (far past the slip radius
    // μ f_n / k_t) the engaged points slide, each pulling back with its
    // Coulomb limit μ f_n along the ball's surface. 3 mm deep on a 10 mm
    // ball the contact lies within acos(0.7) = 46° of the pole, so the
    // backward part of the friction is at least 0.7 μ of the normal force
    // (the tissue heaped ahead of the ball pushes it back too). 1.24 μ here.
    assert!(
        end_drag_ratio > 0.7 * TISSUE_FRICTION,
        "the drag at the end is {end_drag_ratio} of the normal force, under 0.7 μ = {}",
        0.7 * TISSUE_FRICTION
    );
    // The ball's normal is not vertical at the rim of the contact patch, so
    // the ratio of x to z forces may exceed μ slightly; not by much.
    assert!(worst_ratio < 1.5 * TISSUE_FRICTION, "tangential/normal {worst_ratio}");
}
