//! The viscoelastic capsule in the simulator: a preset's `[viscoelastic]`
//! table makes the stepped scene's capsule relax under a held grasp as the
//! Prony series says, and `[preconditioning]` softens it per loading cycle.

use glam::DVec3;
use keyhole::engine::interior::Demiray3d;
use keyhole::engine::viscous::Prony;
use keyhole::io::preset::{Preconditioning, Viscoelastic};
use keyhole::mechanics::material::{MembraneLaw, NeoHookean};
use keyhole::sim::instrument::{Grasper, Instrument, InstrumentRole, TipShape, TrocarPose};
use keyhole::sim::organ_source::MeshKind;
use keyhole::sim::runtime::{Command, Pacing, Physics, SceneConfig};
use keyhole::sim::spleen::{Attachment, OrganBody, SceneSetup, Simulation};

const TAU: f64 = 0.1;
const G: f64 = 0.4;
const RAMP_STEPS: usize = 10;
const HOLD_STEPS: usize = 300;

/// The grasp force (N, along the lift) at every step of a grasp at the
/// organ's top lifted 4 mm in 20 ms and held 0.6 s, capsule law `mu`
/// (neo-Hookean), relaxing by `relaxation`.
fn grasp_and_hold(mu: f64, relaxation: Option<Prony>) -> Vec<f64> {
    let organ = OrganBody::bundled_spleen(4, 8.0, Attachment::default()).unwrap();
    let top = DVec3::from_array(organ.tets.vertices[organ.top_node_near(0.0, 0.0, 8.0).unwrap()]);
    let law = NeoHookean::new(mu).unwrap();
    let park = Instrument {
        shape: TipShape::BallProbe { radius: 5.0 },
        pose: TrocarPose::above(top + DVec3::X * 80.0, -40.0),
    };
    let mut sim = Simulation::new(
        organ,
        &law,
        Demiray3d::spleen_default(),
        SceneSetup { relaxation, ..SceneSetup::elastic(Attachment::default(), vec![park], false) },
    )
    .unwrap();
    sim.damping = 50.0;
    let jaws = |lift: f64| TrocarPose::above(top + DVec3::Z * lift, 0.0);
    let grasper = Grasper { reach: 5.0, ..Grasper::laparoscopic(jaws(0.0)) };
    assert!(sim.grasp(&grasper) > 0, "the jaws caught nothing");
    let mut forces = vec![];
    for s in 1..=RAMP_STEPS + HOLD_STEPS {
        sim.move_grasp(jaws(4.0 * (s as f64 / RAMP_STEPS as f64).min(1.0)));
        let r = sim.step().unwrap();
        assert!(!r.slipped);
        forces.push(-r.grasp_force.z);
    }
    forces
}

#[test]
fn a_held_grasp_relaxes_as_the_prony_series_says() {
    let mu = 0.05;
    let prony = Prony::new(vec![G], vec![TAU]).unwrap();
    let viscous = grasp_and_hold(mu, Some(prony.clone()));
    let instant = grasp_and_hold(mu, None);
    let relaxed = grasp_and_hold(mu * prony.g_inf(), None);
    let hold = RAMP_STEPS - 1;
    let end = viscous.len() - 1;
    for (name, f) in [("viscous", &viscous), ("elastic μ", &instant), ("elastic g∞μ", &relaxed)] {
        eprintln!(
            "{name}: hold start {:.5} N, after τ {:.5} N, end {:.5} N",
            f[hold],
            f[hold + (TAU / 0.002) as usize],
            f[end]
        );
    }
    // The elastic capsule holds its force (the lift is over).
    assert!((instant[end] / instant[hold + 25] - 1.0).abs() < 0.01, "{} → {}", instant[hold + 25], instant[end]);
    // Six relaxation times into the hold the viscous capsule is the
    // relaxed one (g∞ μ), to within what e^{-6} and the interior leave.
    assert!((viscous[end] / relaxed[end] - 1.0).abs() < 0.03, "{} against {}", viscous[end], relaxed[end]);
    // At the start of the hold it is stiffer than relaxed, not stiffer than instantaneous.
    assert!(viscous[hold] > 1.05 * viscous[end], "{} → {}", viscous[hold], viscous[end]);
    assert!(viscous[hold] <= 1.02 * instant[hold], "{} against {}", viscous[hold], instant[hold]);
    // Once the lift's own transient has died out (50 ms: the elastic runs
    // are steady by then) it relaxes monotonically, with the series' time:
    // one τ later about e⁻¹ of the excess over the relaxed force is left.
    let settled = hold + 25;
    for k in settled + 1..end {
        assert!(viscous[k] <= viscous[k - 1] * (1.0 + 1e-4), "rose at step {k}");
    }
    let excess = |k: usize| viscous[k] - viscous[end];
    let left = excess(settled + (TAU / 0.002) as usize) / excess(settled);
    eprintln!("after τ: {left:.3} of the excess left (e⁻¹ = 0.368)");
    assert!((0.2..0.6).contains(&left), "{left}");
}

/// The runtime builds its scene with the preset's tables: the scene with
/// `[viscoelastic]` steps, and each new touch of the probe is a loading
/// cycle that softens the capsule modulus as `[preconditioning]` says.
#[test]
fn the_runtime_takes_the_presets_viscoelastic_and_preconditioning_tables() {
    let mut config = SceneConfig { pacing: Pacing::Manual, cavity: false, ..SceneConfig::default() };
    config.organ.mesh = MeshKind::Lattice;
    config.preset.viscoelastic = Some(Viscoelastic { g: vec![G], tau_s: vec![TAU] });
    config.preset.preconditioning = Some(Preconditioning { softening: 0.3, cycles_scale: 1.0 });
    let top = {
        let organ = config.build_organ().unwrap();
        keyhole::sim::runtime::top_of(&organ)
    };
    let park = TrocarPose::above(top + DVec3::new(60.0, 0.0, 40.0), 0.0);
    let probe = |d: f64| TrocarPose::above(top, d);
    config.poses = Some([probe(-1.0), park]);
    let law = Physics::law_for(&config).unwrap();
    let mu = law.modulus();
    let mut physics = Physics::new(&law, config.clone()).unwrap();
    let want = |cycle: usize| mu * config.preset.preconditioning.unwrap().modulus_factor(cycle);
    for cycle in 1..=2 {
        for (depth, steps) in [(2.0, 40), (-3.0, 40)] {
            physics.apply(Command::SetPose { role: InstrumentRole::Probe, pose: probe(depth) }).unwrap();
            physics.apply(Command::Step(steps)).unwrap();
        }
        assert_eq!(physics.loading_cycle(), cycle);
        assert!(
            (law.modulus() / want(cycle) - 1.0).abs() < 1e-12,
            "cycle {cycle}: μ {} against {}",
            law.modulus(),
            want(cycle)
        );
    }
    assert!(law.modulus() < 0.9 * mu);
}
