use super::*;
use crate::engine::capsule::MembraneElement;
use crate::engine::solver::V3;
use crate::mechanics::material::FungDemiray;
use crate::mechanics::material::{Law, LawKind, MembraneLaw};
use crate::sim::instrument::TrocarPose;
use glam::DVec3;

#[test]
fn live_law_is_the_law_it_was_set_to() {
    let cap1 = Law::FungDemiray(FungDemiray::new(0.174839, 2.68764).unwrap());
    let live = LiveLaw::new(cap1);
    assert_eq!(live.get().unwrap(), cap1);
    assert_eq!(live.modulus(), 0.174839);
    let (i1, i2) = (2.3, 1.4);
    assert_eq!(live.invariants(i1, i2).unwrap(), cap1.invariants(i1, i2).unwrap());
    let neo = LawKind::NeoHookean.build(&[0.05]).unwrap();
    live.set(neo);
    assert_eq!(live.get().unwrap(), neo);
    assert_eq!(live.name(), "neo-hookean");
    assert_eq!(live.tensions(1.2, 0.9).unwrap(), neo.tensions(1.2, 0.9).unwrap());
}

#[test]
fn triangle_stretches_reproduce_the_capsule_element_energy() {
    // A skew reference triangle, deformed by a general map: the element's
    // energy A₀·w(λ1, λ2) from the metric's stretches must equal the
    // capsule element's own (deformation-gradient) energy.
    let rest: Vec<V3> = vec![[0.1, -0.2, 0.05], [1.3, 0.1, -0.1], [0.4, 1.1, 0.2]];
    let x: Vec<V3> = vec![[0.0, -0.1, 0.3], [1.6, 0.3, -0.2], [0.2, 1.5, 0.6]];
    let field = TensionField::new(&rest, &[[0, 1, 2]]);
    let law = FungDemiray::new(0.2, 2.0).unwrap();
    let element = MembraneElement::new(0, [0, 1, 2], [rest[0], rest[1], rest[2]]).unwrap();
    let (l1, l2) = field.stretches(&x, 0);
    assert!(l1 >= l2 && l2 > 0.0);
    let w = element.area * law.energy(l1, l2).unwrap();
    let e = element.energy(&law, &x).unwrap();
    assert!((w - e).abs() < 1e-12 * e.abs(), "{w} vs {e}");
    // A uniaxial stretch of a flat triangle by 1.3 along x: λ = (1.3, 1).
    let flat: Vec<V3> = vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.5, 1.0, 0.0]];
    let pulled: Vec<V3> = flat.iter().map(|p| [1.3 * p[0], p[1], p[2]]).collect();
    let field = TensionField::new(&flat, &[[0, 1, 2]]);
    let (l1, l2) = field.stretches(&pulled, 0);
    assert!((l1 - 1.3).abs() < 1e-12 && (l2 - 1.0).abs() < 1e-12);
    let t = field.tensions(&law, &pulled)[0];
    assert!((t - law.tensions(1.3, 1.0).unwrap().t1).abs() < 1e-12);
    // Rigid motion: no tension; compression: none either.
    assert_eq!(field.tensions(&law, &flat)[0], 0.0);
    let squeezed: Vec<V3> = flat.iter().map(|p| [0.8 * p[0], 0.8 * p[1], 0.0]).collect();
    assert_eq!(field.tensions(&law, &squeezed)[0], 0.0);
}

/// The driven pose follows a far target at the speed limit, along the
/// port, and lands on a near one exactly; the jaws do not wait.
#[test]
fn instruments_follow_their_targets_at_a_bounded_tip_speed() {
    let from = TrocarPose::above(DVec3::ZERO, -10.0);
    let to = TrocarPose { jaw: 0.0, ..TrocarPose::above(DVec3::ZERO, 5.0) };
    let step = MAX_TIP_SPEED * 0.002;
    let mut pose = TrocarPose { jaw: 0.6, ..from };
    let mut steps = 0;
    while (pose.tip() - to.tip()).length() > 1e-9 {
        let next = follow(&pose, &to, step);
        assert!((next.tip() - pose.tip()).length() <= step + 1e-12);
        assert!((next.pivot - from.pivot).length() < 1e-9 && (next.direction - from.direction).length() < 1e-12);
        assert_eq!(next.jaw, 0.0);
        pose = next;
        steps += 1;
        assert!(steps < 1000, "never arrived");
    }
    // 15 mm at 0.5 mm a step.
    assert_eq!(steps, (15.0 / step).ceil() as usize);
}

#[test]
fn script_interpolates_and_holds() {
    let a = TrocarPose::above(DVec3::ZERO, 0.0);
    let b = TrocarPose { insertion: a.insertion + 4.0, jaw: 1.0, ..a };
    let s = Script::probe_press([a, a], 4.0, 1.0, 2);
    assert!(s.validate().is_ok());
    assert_eq!(s.duration(), 2.0);
    assert_eq!(s.poses_at(-1.0)[0], a);
    assert!((s.poses_at(0.25)[0].insertion - (a.insertion + 2.0)).abs() < 1e-12);
    assert!((s.poses_at(1.5)[0].insertion - (a.insertion + 4.0)).abs() < 1e-12);
    assert_eq!(s.poses_at(10.0)[0], a);
    let s = Script { keys: vec![(0.0, [a, a]), (2.0, [a, b])] };
    assert!((s.poses_at(1.0)[1].jaw - 0.5).abs() < 1e-12);
    assert!(Script { keys: vec![] }.validate().is_err());
    assert!(Script { keys: vec![(1.0, [a, a]), (0.5, [a, a])] }.validate().is_err());
    assert!(Script { keys: vec![(f64::NAN, [a, a])] }.validate().is_err());
}
