//! A preset's viscoelastic and preconditioning terms honoured by the engine:
//! the clamped patch indented on a fast ramp and held relaxes as the QLV
//! prediction built on the engine's own elastic force, and a preset written
//! by the diagnosis of a synthetic relaxation recording drives the engine's
//! hold to the diagnosed relaxation. Coarse mesh, few steps: fast.

use keyhole::engine::viscous::Prony;
use keyhole::identify::diagnose::{
    self,
    hypotheses::{qlv_recursive, Kind},
};
use keyhole::identify::synth;
use keyhole::mechanics::material::NeoHookean;
use keyhole::mechanics::membrane::Geometry;
use keyhole::rigs::hold::{indent_hold, HoldProtocol, HoldRun};
use keyhole::rigs::patch::indent_stuck;

const RESOLUTION: usize = 16;

/// Hold samples after the ramp: `(t − t_ramp, F / F_end-of-ramp-elastic)`.
fn relaxation(run: &HoldRun, ramp_s: f64) -> Vec<(f64, f64, f64)> {
    let f_el = run.samples.iter().find(|s| s.time >= ramp_s - 1e-9).unwrap().elastic_force;
    run.samples
        .iter()
        .filter(|s| s.time >= ramp_s - 1e-9)
        .map(|s| (s.time - ramp_s, s.force / f_el, s.elastic_force / f_el))
        .collect()
}

#[test]
fn hold_relaxes_as_qlv_on_the_engines_elastic_force() {
    let law = NeoHookean::new(0.15).unwrap();
    let geometry = Geometry::SEED_RIG;
    let (g, tau) = (0.35, 0.8);
    let prony = Prony::new(vec![g], vec![tau]).unwrap();
    let protocol = HoldProtocol { depth: 5.0, ramp_s: 0.04, hold_s: 3.0, dt: 0.02 };
    let run = indent_hold(&law, geometry, RESOLUTION, protocol, &prony, None).unwrap();
    assert_eq!(run.samples.len(), 1 + 2 + 150);
    // Exactly the analysis' recursion applied to the engine's elastic force.
    let time: Vec<f64> = run.samples.iter().map(|s| s.time).collect();
    let predicted = qlv_recursive(&time, run.samples.iter().map(|s| s.elastic_force), g, tau);
    let f_max = run.samples.iter().fold(0.0f64, |m, s| m.max(s.force.abs()));
    for (s, p) in run.samples.iter().zip(&predicted) {
        assert!((s.force - p).abs() < 1e-6 * f_max, "t = {}: engine {} vs QLV {}", s.time, s.force, p);
    }
    // After a fast ramp the shape barely creeps, so F/F_elastic is G(t)
    // (the ramp's history centred at half the ramp time).
    for (t, ratio, elastic) in relaxation(&run, protocol.ramp_s) {
        assert!((elastic - 1.0).abs() < 0.01, "elastic force drifts during the hold: {elastic} at {t} s");
        let want = prony.relaxation(t + 0.5 * protocol.ramp_s);
        assert!((ratio - want).abs() < 0.02 * want, "t = {t}: F/F_el = {ratio}, G = {want}");
    }
    let last = run.samples.last().unwrap();
    assert!(last.force < 0.70 * last.elastic_force, "relaxed by {}", last.force / last.elastic_force);
    // With no relaxation the hold is the quasi-static engine's force.
    let elastic = indent_hold(
        &law,
        geometry,
        RESOLUTION,
        HoldProtocol { hold_s: 0.2, ..protocol },
        &Prony::new(vec![], vec![]).unwrap(),
        None,
    )
    .unwrap();
    let stuck = indent_stuck(&law, geometry, RESOLUTION, &[protocol.depth], &[], None).unwrap().points[0].force;
    let end = elastic.samples.last().unwrap();
    assert_eq!(end.force, end.elastic_force);
    assert!((end.force - stuck).abs() < 1e-4 * stuck, "elastic hold {} vs quasi-static {stuck}", end.force);
}

#[test]
fn preconditioned_cycles_soften_the_engine() {
    let mut preset =
        keyhole::io::preset::Preset::new("p", keyhole::mechanics::material::LawKind::FungDemiray, &[0.2, 2.0], 0.0);
    preset.preconditioning = Some(keyhole::io::preset::Preconditioning { softening: 0.25, cycles_scale: 1.2 });
    let protocol = HoldProtocol { depth: 4.0, ramp_s: 0.04, hold_s: 0.0, dt: 0.02 };
    let none = Prony::new(vec![], vec![]).unwrap();
    let force = |cycle: usize| {
        let law = preset.law_for_cycle(cycle).unwrap();
        indent_hold(&law, Geometry::SEED_RIG, RESOLUTION, protocol, &none, None).unwrap().samples.last().unwrap().force
    };
    let f1 = force(1);
    for c in [2, 4] {
        let want = preset.preconditioning.unwrap().modulus_factor(c);
        let got = force(c) / f1;
        // Linear in μ up to the patch's inertia, which does not soften (~1e-4).
        assert!((got - want).abs() < 1e-3 * want, "cycle {c}: force ratio {got}, modulus factor {want}");
    }
}

#[test]
fn diagnosed_preset_drives_the_engine_hold_to_the_diagnosed_relaxation() {
    let case = synth::generate(Kind::ViscoelasticRelaxation, 3, 400).unwrap();
    let d = diagnose::diagnose(&case.recordings, &diagnose::Options::default(), None).unwrap();
    assert_eq!(d.extended().kind, Kind::ViscoelasticRelaxation);
    let preset = diagnose::extended_preset(&d, "case");
    let v = preset.viscoelastic.clone().expect("[viscoelastic] written");
    // Through the TOML text, as the simulator would load it.
    let preset = keyhole::io::preset::Preset::parse(&preset.to_toml(), std::path::Path::new("case.toml")).unwrap();
    assert_eq!(preset.viscoelastic.as_ref(), Some(&v));
    let truth_g = case.truth.main.unwrap();
    assert!((v.g[0] - truth_g).abs() < 0.2 * truth_g, "diagnosed g {} vs true {truth_g}", v.g[0]);
    let prony = Prony::from_preset(&v).unwrap();
    let tau = v.tau_s[0];
    let dt = tau / 25.0;
    let protocol = HoldProtocol { depth: 6.0, ramp_s: 2.0 * dt, hold_s: 75.0 * dt, dt };
    let law = preset.law().unwrap();
    let run = indent_hold(&law, Geometry::SEED_RIG, RESOLUTION, protocol, &prony, None).unwrap();
    for (t, ratio, _) in relaxation(&run, protocol.ramp_s) {
        let want = prony.relaxation(t + 0.5 * protocol.ramp_s);
        assert!((ratio - want).abs() < 0.02 * want, "t = {t}: engine F/F_el = {ratio}, diagnosed G = {want}");
    }
    let relaxed = 1.0 - run.samples.last().unwrap().force / run.samples.last().unwrap().elastic_force;
    let want = v.g[0] * (1.0 - (-(protocol.hold_s + 0.5 * protocol.ramp_s) / tau).exp());
    assert!((relaxed - want).abs() < 0.02, "engine relaxed {relaxed}, diagnosed {want}");
}
