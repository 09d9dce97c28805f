use super::friction::friction_term;
use super::tip::SHAFT_LENGTH;
use super::*;
use crate::engine::solver::{ForceField, V3};
use glam::DVec3;
use parry3d_f64::math::Pose;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{Ball, Cylinder};

#[test]
fn fulcrum_inverts_handle_motion() {
    let pivot = DVec3::new(0.0, 0.0, 100.0);
    let a = TrocarPose::from_handle(pivot, DVec3::new(-50.0, 0.0, 200.0), 120.0, 0.0, 0.0).unwrap();
    let b = TrocarPose::from_handle(pivot, DVec3::new(-40.0, 0.0, 200.0), 120.0, 0.0, 0.0).unwrap();
    // Handle moved +x: tip moves −x.
    assert!(b.tip().x < a.tip().x);
    assert!(((a.tip() - pivot).length() - 120.0).abs() < 1e-12);
    assert!(TrocarPose::from_handle(pivot, pivot, 1.0, 0.0, 0.0).is_none());
}

/// A port on the z axis at height `z`, the shaft pointing up (+z),
/// inserted `insertion` mm and rolled `roll`.
fn upward_port(z: f64, insertion: f64, roll: f64) -> TrocarPose {
    TrocarPose { pivot: DVec3::new(0.0, 0.0, z), direction: DVec3::Z, insertion, roll, jaw: 0.0 }
}

#[test]
fn flat_probe_pushes_points_out_through_its_face() {
    let probe = Instrument { shape: TipShape::FlatProbe { radius: 2.25 }, pose: upward_port(-100.0, 105.0, 0.3) };
    // Tip face at z = 5; a point just behind it on the axis is inside.
    let q = probe.penetration(DVec3::new(0.5, 0.0, 4.9)).unwrap();
    assert!((q - DVec3::new(0.5, 0.0, 5.0)).length() < 1e-12);
    assert!(probe.penetration(DVec3::new(0.5, 0.0, 5.1)).is_none());
    assert!(probe.penetration(DVec3::new(3.0, 0.0, 4.0)).is_none());
    let ball = Instrument { shape: TipShape::BallProbe { radius: 2.0 }, ..probe };
    let q = ball.penetration(DVec3::new(0.0, 0.0, 4.5)).unwrap();
    assert!((q.z - 5.0).abs() < 1e-12);
}

/// The axis-only rejection never drops a point parry calls inside: over
/// points scattered round tilted, rolled tips of both shapes, the
/// penetration with the rejection equals parry's answer alone.
#[test]
fn cheap_rejection_agrees_with_parry() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let pose =
        TrocarPose::from_handle(DVec3::new(5.0, -3.0, 80.0), DVec3::new(40.0, 20.0, 190.0), 95.0, 0.8, 0.0).unwrap();
    for shape in [TipShape::FlatProbe { radius: 2.25 }, TipShape::BallProbe { radius: 4.0 }] {
        let tool = Instrument { shape, pose };
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..20_000 {
            let offset =
                DVec3::new(rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0));
            let p = tool.pose.tip() + offset - tool.pose.direction * 2.0;
            let rot = tool.pose.rotation();
            let parry = match shape {
                TipShape::FlatProbe { radius } => {
                    let c = tool.pose.tip() - tool.pose.direction * (0.5 * SHAFT_LENGTH);
                    let pr =
                        Cylinder::new(0.5 * SHAFT_LENGTH, radius).project_point(&Pose::from_parts(c, rot), p, false);
                    pr.is_inside.then_some(pr.point)
                }
                TipShape::BallProbe { radius } => {
                    let c = tool.pose.tip() - tool.pose.direction * radius;
                    let pr = Ball::new(radius).project_point(&Pose::from_parts(c, rot), p, false);
                    pr.is_inside.then_some(pr.point)
                }
            };
            assert_eq!(tool.penetration(p), parry, "{shape:?} at {p}");
            if parry.is_some() {
                inside += 1;
            } else {
                outside += 1;
            }
        }
        assert!(inside > 1000 && outside > 1000, "{shape:?}: {inside} inside, {outside} outside");
    }
}

/// The friction potential's gradient and Hessian match finite
/// differences in stick and in slip.
#[test]
fn friction_term_derivatives_match_finite_differences() {
    let n = DVec3::new(0.3, -0.2, 0.9).normalize();
    let a = DVec3::new(0.1, 0.2, -0.1);
    for (p, limit) in [(DVec3::new(0.15, 0.22, 0.0), 10.0), (DVec3::new(1.5, -0.7, 0.4), 0.5)] {
        let t = friction_term(p, a, n, 2.0, limit);
        let h = 1e-6;
        for i in 0..3 {
            let mut e = DVec3::ZERO;
            e[i] = h;
            let fd = (friction_term(p + e, a, n, 2.0, limit).energy - friction_term(p - e, a, n, 2.0, limit).energy)
                / (2.0 * h);
            assert!((fd - t.grad[i]).abs() < 1e-7, "grad {i}: {fd} vs {}", t.grad[i]);
            let gp = friction_term(p + e, a, n, 2.0, limit).grad;
            let gm = friction_term(p - e, a, n, 2.0, limit).grad;
            for j in 0..3 {
                let fd = (gp[j] - gm[j]) / (2.0 * h);
                assert!((fd - t.hess[3 * j + i]).abs() < 1e-6, "hess {j}{i}: {fd} vs {}", t.hess[3 * j + i]);
            }
        }
        // Never more than the Coulomb limit, never any normal component.
        assert!(t.grad.length() <= limit + 1e-12 && t.grad.dot(n).abs() < 1e-12);
    }
}

/// A vertical port 100 mm above `(x, 0, 0)`, the tip at `z = 0`.
fn vertical_port(x: f64) -> TrocarPose {
    TrocarPose { pivot: DVec3::new(x, 0.0, 100.0), direction: DVec3::NEG_Z, insertion: 100.0, roll: 0.0, jaw: 0.0 }
}

/// A node pressed by a flat probe that then moves sideways: it is carried
/// along (stick) while the spring force is under μ f_n and slides at
/// exactly μ f_n beyond.
#[test]
fn friction_sticks_then_slides_at_the_coulomb_limit() {
    let pose = vertical_port;
    let probe = |x: f64| Instrument { shape: TipShape::FlatProbe { radius: 5.0 }, pose: pose(x) };
    let set = instrument_set(vec![probe(0.0)]);
    let contact = Contact { instruments: set.clone(), points: node_points(&[0]), stiffness: 100.0 };
    let friction = Friction::new(&contact, 0.3);
    // The node 0.01 mm behind the face: normal force 1 N, limit 0.3 N.
    let x = vec![[0.0, 0.0, 0.01]];
    friction.update(&x);
    assert_eq!(friction.engaged(), 1);
    let force = |shift: f64| {
        *set.write().unwrap() = vec![probe(shift)];
        let mut g = vec![[0.0; 3]];
        friction.accumulate(&x, &mut g, None).unwrap();
        DVec3::from_array(g[0])
    };
    // Tool moved +x by 1 µm: the node is held back elastically, 0.1 N.
    let f = force(0.001);
    assert!((f.x + 0.1).abs() < 1e-9 && f.y.abs() < 1e-12 && f.z.abs() < 1e-12, "{f}");
    // Moved 1 mm: beyond the slip radius (3 µm): exactly the Coulomb limit.
    let f = force(1.0);
    assert!((f.x + 0.3).abs() < 1e-9, "{f}");
    // After the step the anchor slides with the tool: the node sits at
    // the slip radius behind it, still pulled at the limit.
    friction.update(&x);
    let f = force(1.0);
    assert!((f.x + 0.3).abs() < 1e-9, "{f}");
    // Reaction on the tool: opposite to the force on the node.
    let mut on_tool = [Reaction { force: DVec3::ZERO, torque: DVec3::ZERO, contacts: 0 }];
    friction.add_reactions(&x, &mut on_tool);
    assert!((on_tool[0].force.x + 0.3).abs() < 1e-9);
    // Lifting the tool off releases the node.
    *set.write().unwrap() = vec![Instrument { pose: TrocarPose { insertion: 90.0, ..pose(1.0) }, ..probe(1.0) }];
    friction.update(&x);
    assert_eq!(friction.engaged(), 0);
}

#[test]
fn contact_gradient_matches_finite_differences_and_reaction() {
    let probe = Instrument { shape: TipShape::BallProbe { radius: 3.0 }, pose: upward_port(-50.0, 50.0, 0.0) };
    let c = Contact { instruments: instrument_set(vec![probe]), points: node_points(&[0, 1]), stiffness: 10.0 };
    let x = vec![[0.4, 0.3, -0.5], [5.0, 0.0, 0.0]];
    let mut g = vec![[0.0; 3]; 2];
    c.accumulate(&x, &mut g, None).unwrap();
    let fd = crate::testing::central_gradient(&x, 1e-7, |y| c.energy(y).unwrap());
    for (i, (fd, an)) in fd[0].iter().zip(g[0]).enumerate() {
        assert!((fd - an).abs() < 1e-5, "{i}: {fd} vs {an}");
    }
    assert_eq!(g[1], [0.0; 3]);
    let r = c.reactions(&x);
    assert_eq!(r[0].contacts, 1);
    // Newton's third law: the tool feels minus the force on the nodes.
    assert!((r[0].force - DVec3::new(g[0][0], g[0][1], g[0][2])).length() < 1e-12);
}

/// A point inside a triangle pressed by a flat probe (and held by jaws):
/// contact, friction and grasp spread their force and stiffness over the
/// triangle's nodes by the barycentric weights. On a flat face both penalty Hessians are
/// exact (the projection is affine), so the assembled stencil Hessians
/// are checked against finite differences of the gradients, and the
/// gradients against differences of the energies.
#[test]
fn triangle_points_spread_contact_and_friction_over_their_nodes() {
    use crate::engine::solver::TissueSystem;
    let pose = vertical_port;
    let probe = |x: f64| Instrument { shape: TipShape::FlatProbe { radius: 20.0 }, pose: pose(x) };
    let set = instrument_set(vec![probe(0.0)]);
    let point = SurfacePoint::in_triangle([0, 1, 2], TRIANGLE_POINTS[0]);
    let contact = Contact { instruments: set.clone(), points: vec![point], stiffness: 10.0 };
    // The face is at z = 0; the point is 0.15 mm behind it, one node is in front.
    let x = vec![[-3.0, -2.0, 0.3], [3.0, -1.0, -0.5], [0.0, 3.0, 0.2]];
    assert!((point.position(&x).z - 0.15).abs() < 1e-12);
    let friction = Friction::new(&contact, 0.3);
    friction.update(&x);
    assert_eq!(friction.engaged(), 1);
    // The tool moved 10 µm sideways: friction in its stick range.
    *set.write().unwrap() = vec![probe(0.01)];
    // Jaws holding the point 1 mm off where it is.
    let held = Held { candidate: 0, local: DVec3::new(0.3, -1.0, 0.2) };
    let grasp = std::sync::Arc::new(std::sync::RwLock::new(GraspState { held: vec![held], pose: Some(pose(0.0)) }));
    let h = 1e-6;
    for which in ["contact", "friction", "grasp"] {
        let boxed = || -> Box<dyn ForceField + '_> {
            match which {
                "contact" => Box::new(Contact { instruments: set.clone(), points: vec![point], stiffness: 10.0 }),
                "friction" => Box::new(friction.clone()),
                _ => Box::new(Grasp { state: grasp.clone(), candidates: vec![point], stiffness: 7.0 }),
            }
        };
        let field = boxed();
        let grad = |x: &[V3]| {
            let mut g = vec![[0.0; 3]; 3];
            field.accumulate(x, &mut g, None).unwrap();
            g
        };
        let g = grad(&x);
        assert!(g.iter().flatten().any(|v| v.abs() > 1e-3), "{which} acts: {g:?}");
        let k = TissueSystem::new(&[false; 3], vec![boxed()]).unwrap().dense_hessian(&x).unwrap();
        for (n, i) in (0..3).flat_map(|n| (0..3).map(move |i| (n, i))) {
            let (xp, xm) = crate::testing::nudged(&x, n, i, h);
            let fd = (field.energy(&xp).unwrap() - field.energy(&xm).unwrap()) / (2.0 * h);
            assert!((fd - g[n][i]).abs() < 1e-6, "{which} grad {n}.{i}: {fd} vs {}", g[n][i]);
            let (gp, gm) = (grad(&xp), grad(&xm));
            for (m, j) in (0..3).flat_map(|m| (0..3).map(move |j| (m, j))) {
                let fd = (gp[m][j] - gm[m][j]) / (2.0 * h);
                let an = k[(3 * m + j) * 9 + 3 * n + i];
                assert!((fd - an).abs() < 1e-5, "{which} hess {m}.{j},{n}.{i}: {fd} vs {an}");
            }
        }
    }
    // Newton's third law over the triangle: the tool feels minus the sum
    // of the forces on the three nodes, and the weights share the push.
    let mut g = vec![[0.0; 3]; 3];
    contact.accumulate(&x, &mut g, None).unwrap();
    let on_nodes = g.iter().fold(DVec3::ZERO, |a, v| a + DVec3::from_array(*v));
    let r = contact.reactions(&x);
    assert_eq!(r[0].contacts, 1);
    assert!((r[0].force - on_nodes).length() < 1e-12 && (on_nodes.z - 10.0 * 0.15).abs() < 1e-12);
    assert!((g[0][2] / g[1][2] - 4.0).abs() < 1e-12, "weights 2/3 : 1/6");
}
