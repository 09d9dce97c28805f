//! The physics thread of the interactive simulator (`keyhole::sim::runtime`): it
//! starts, steps in real time and reports its real-time factor; live tissue
//! edits change what an indenting probe feels; the grasper holds tissue;
//! shutdown joins the thread and hands back the exercise.

use glam::DVec3;
use keyhole::io::preset::bundled::Parameter;
use keyhole::sim::instrument::{InstrumentRole, TrocarPose};
use keyhole::sim::runtime::{Command, Pacing, Physics, Runtime, SceneConfig, Script, Snapshot};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Probe straight above the organ's top, `depth` mm into it (negative:
/// above); grasper parked well away.
fn poses(top: DVec3, depth: f64) -> [TrocarPose; 2] {
    let park = TrocarPose::above(top + DVec3::new(60.0, 0.0, 40.0), 0.0);
    [TrocarPose::above(top, depth), park]
}

/// The top of the organ the runtime builds by default (the graded spleen).
fn organ_top() -> DVec3 {
    keyhole::sim::runtime::top_of(&SceneConfig::default().build_organ().unwrap())
}

fn manual(top: DVec3) -> SceneConfig {
    SceneConfig { pacing: Pacing::Manual, cavity: false, poses: Some(poses(top, -1.0)), ..Default::default() }
}

/// Waits until the thread has published a snapshot with at least `step` steps.
fn wait_for(rt: &Runtime, step: u64) -> Arc<Snapshot> {
    let t0 = Instant::now();
    loop {
        let s = rt.snapshot();
        if s.step >= step {
            return s;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no snapshot at step {step} (at {})", s.step);
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn thread_steps_in_real_time_reports_its_rate_and_joins() {
    let rt = Runtime::start(SceneConfig::default()).unwrap();
    // The front end's controls start where the physics' instruments are.
    let info = rt.info().clone();
    assert_eq!(info.controls().frame().poses, info.initial_poses);
    assert_eq!(rt.snapshot().instruments.map(|i| i.pose), info.initial_poses);
    let surface = rt.surface();
    assert!(surface.triangles.len() > 100);
    assert!(surface.triangles.iter().flatten().all(|&i| (i as usize) < surface.rest.len()));
    let t0 = Instant::now();
    std::thread::sleep(Duration::from_millis(700));
    let s = rt.snapshot();
    let wall = t0.elapsed().as_secs_f64();
    eprintln!(
        "after {wall:.2} s wall: {} steps, sim time {:.3} s, real-time factor {:.2}, behind {}, last step {:.2} ms",
        s.step, s.time, s.real_time_factor, s.behind_real_time, s.step_ms
    );
    // Correctness, not speed (a loaded machine steps less, never wrongly):
    // it stepped, simulated time is the steps counted times dt, and it never
    // runs ahead of the wall clock (whose owed steps it may catch up by at
    // most `max_catch_up` at once).
    let config = SceneConfig::default();
    assert!(s.step > 0, "the physics thread never stepped");
    assert!((s.time - s.step as f64 * config.dt).abs() < 1e-9 * s.step as f64, "{} s after {} steps", s.time, s.step);
    assert!(s.time <= wall + 0.05, "simulated time ran ahead of the wall clock: {} s in {wall} s", s.time);
    assert!(s.real_time_factor.is_finite() && s.real_time_factor <= 1.1, "real-time factor {}", s.real_time_factor);
    // A factor well below 1 must be flagged (both ways: `behind_real_time_is_reported_both_ways`)
    // once the thread has judged it: its meter judges over at least 0.2 s of
    // steps, which 100 steps slower than 0.8 of real time always span (a
    // starved thread's first snapshot, after one slow step, is not judged).
    if s.step >= 100 && s.real_time_factor < 0.8 {
        assert!(s.behind_real_time);
    }
    assert_eq!(s.positions.len(), surface.rest.len());
    assert_eq!(s.tension_ratio.len(), surface.triangles.len());
    assert!(s.error.is_none(), "{:?}", s.error);
    // Pause: stepping stops.
    rt.send(Command::Pause(true)).unwrap();
    let t0 = Instant::now();
    let a = loop {
        let a = rt.snapshot();
        if a.paused {
            break a;
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "the pause never arrived");
        std::thread::sleep(Duration::from_millis(5));
    };
    std::thread::sleep(Duration::from_millis(150));
    let b = rt.snapshot();
    assert!(a.paused && b.step == a.step, "stepped while paused: {} → {}", a.step, b.step);
    let exercise = rt.shutdown().unwrap();
    assert!(exercise.report().elapsed_s > 0.0);
}

/// The snapshot after `seconds` of a thread stepping the scene with time
/// step `dt` against the wall clock.
fn paced_for(dt: f64, seconds: f64) -> Arc<Snapshot> {
    let rt = Runtime::start(SceneConfig { dt, cavity: false, ..Default::default() }).unwrap();
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let s = rt.snapshot();
    eprintln!(
        "dt {dt} s after {seconds} s: {} steps, sim {:.4} s, real-time factor {:.3}, behind {}, step {:.2} ms",
        s.step, s.time, s.real_time_factor, s.behind_real_time, s.step_ms
    );
    assert!(s.error.is_none(), "{:?}", s.error);
    rt.shutdown().unwrap();
    s
}

/// `behind_real_time` says whether the physics keeps up, either way, on any
/// machine: with a 10 µs step (100 000 steps a second, far beyond any
/// machine) it is behind; with a 100 ms step (10 steps a second; a step
/// takes milliseconds, and it would need 100 ms to fall behind) it keeps up
/// and its factor is 1.
#[test]
fn behind_real_time_is_reported_both_ways() {
    let fast = paced_for(1e-5, 0.7);
    assert!(fast.step > 0);
    assert!(fast.behind_real_time, "a 10 µs step kept up with the wall clock? factor {}", fast.real_time_factor);
    assert!(fast.real_time_factor < 0.95, "factor {}", fast.real_time_factor);
    let slow = paced_for(0.1, 1.5);
    assert!(slow.step >= 5, "{} steps of 100 ms in 1.5 s", slow.step);
    assert!(!slow.behind_real_time, "a 100 ms step said to fall behind: factor {}", slow.real_time_factor);
    assert!((slow.real_time_factor - 1.0).abs() < 0.1, "factor {}", slow.real_time_factor);
}

#[test]
fn live_capsule_and_interior_edits_change_the_probe_force() {
    let top = organ_top();
    let config = manual(top);
    let start = config.poses.unwrap();
    let rt = Runtime::start(config).unwrap();
    // Press 4 mm in over 0.1 s, then hold.
    let pressed = poses(top, 4.0);
    rt.send(Command::Script(Script { keys: vec![(0.0, start), (0.1, pressed)] })).unwrap();
    rt.send(Command::Step(150)).unwrap();
    let base = wait_for(&rt, 150);
    let f0 = base.instruments[0].force.z;
    assert!(base.instruments[0].contacts > 0 && f0 > 0.01, "the probe does not press: {f0} N");
    // Capsule four times stiffer: takes effect without a rebuild.
    let mu = base.preset.capsule.mu;
    rt.send(Command::SetParameter { parameter: Parameter::CapsuleMu, value: 4.0 * mu }).unwrap();
    rt.send(Command::Step(100)).unwrap();
    let stiff = wait_for(&rt, 250);
    let f1 = stiff.instruments[0].force.z;
    assert_eq!(stiff.preset.capsule.mu, 4.0 * mu);
    // Interior four times stiffer: the fields are rebuilt, state kept.
    let i_mu = keyhole::io::preset::bundled::value(&stiff.preset, Parameter::InteriorMu).unwrap();
    let bulk = keyhole::io::preset::bundled::value(&stiff.preset, Parameter::InteriorBulk).unwrap();
    rt.send(Command::SetParameter { parameter: Parameter::InteriorBulk, value: 4.0 * bulk }).unwrap();
    rt.send(Command::SetParameter { parameter: Parameter::InteriorMu, value: 4.0 * i_mu }).unwrap();
    rt.send(Command::Step(100)).unwrap();
    let firm = wait_for(&rt, 350);
    let f2 = firm.instruments[0].force.z;
    eprintln!("probe force at 4 mm: {f0:.4} N; capsule mu x4: {f1:.4} N; interior x4: {f2:.4} N");
    assert!(f1 > 1.2 * f0, "capsule edit had no effect: {f0} → {f1}");
    assert!(f2 > 1.2 * f1, "interior edit had no effect: {f1} → {f2}");
    assert!((firm.time - 350.0 * 0.002).abs() < 1e-9, "time lost in the rebuild: {}", firm.time);
    assert!(firm.error.is_none(), "{:?}", firm.error);
    // A bad edit is refused, reported, and changes nothing.
    rt.send(Command::SetParameter { parameter: Parameter::CapsuleMu, value: -1.0 }).unwrap();
    rt.send(Command::Step(1)).unwrap();
    let after = wait_for(&rt, 351);
    assert!(after.error.as_deref().unwrap_or("").contains("capsule.mu_N_per_mm"), "{:?}", after.error);
    assert_eq!(after.preset.capsule.mu, 4.0 * mu);
    // The exercise saw the probe's trace from first contact.
    let info = rt.info().clone();
    let ex = rt.shutdown().unwrap();
    let trace = ex.probe_trace();
    assert!(trace.len() > 100, "{} samples in contact", trace.len());
    let deepest = trace.depth_mm.iter().copied().fold(f64::MIN, f64::max);
    assert!(deepest > 3.0 && deepest < 5.0, "deepest {deepest} mm");
    assert!(ex.report().instruments[0].max_force_n >= f2 * 0.99);
    // Exported at the end: metrics as CSV and JSON, the trace as a recording.
    let dir = tempfile::tempdir().unwrap();
    let (csv, json, rec) = (dir.path().join("m.csv"), dir.path().join("m.json"), dir.path().join("probe.csv"));
    ex.report().write(Some(&csv), Some(&json), false).unwrap();
    info.write_probe_recording(&ex, &rec, false).unwrap();
    let back = keyhole::io::recording::Recording::read(&rec).unwrap();
    assert_eq!(back.len(), trace.len());
    assert_eq!(back.probe_radius_mm, info.probe.size());
    assert!(info.write_probe_recording(&ex, &rec, false).is_err(), "overwrote the recording");
}

#[test]
fn grasper_takes_hold_on_closing_and_lets_go_on_opening() {
    let top = organ_top();
    let law = Physics::law_for(&SceneConfig::default()).unwrap();
    // The probe parked, the grasper's jaws open just above the top.
    let park = TrocarPose::above(top + DVec3::new(-60.0, 0.0, 40.0), 0.0);
    let open = TrocarPose { jaw: 0.8, ..TrocarPose::above(top, 0.5) };
    let config = SceneConfig { cavity: false, poses: Some([park, open]), ..Default::default() };
    let mut p = Physics::new(&law, config).unwrap();
    for _ in 0..20 {
        p.step().unwrap();
    }
    assert_eq!(p.snapshot(1.0, false, false).instruments[1].held, 0);
    // Close, then lift 5 mm over 0.25 s: tissue comes along.
    let closed = TrocarPose { jaw: 0.0, ..open };
    p.apply(Command::SetPose { role: InstrumentRole::Grasper, pose: closed }).unwrap();
    p.step().unwrap();
    let held = p.snapshot(1.0, false, false).instruments[1].held;
    assert!(held > 0, "closing jaws on the capsule caught nothing");
    let lifted = TrocarPose { insertion: closed.insertion - 5.0, ..closed };
    p.apply(Command::Script(Script { keys: vec![(0.0, [park, closed]), (0.25, [park, lifted])] })).unwrap();
    for _ in 0..150 {
        p.step().unwrap();
    }
    let s = p.snapshot(1.0, false, false);
    let k = p
        .surface()
        .nodes
        .iter()
        .position(|&n| n == p.simulation_ref().organ.top_node_near(top.x, top.y, 1e-6).unwrap());
    let rise = k.map(|k| s.positions[k][2] as f64 - top.z);
    eprintln!(
        "grasp of {held} nodes, lift 5 mm: pull {:.3} N, top node rose {rise:?} mm",
        s.instruments[1].force.length()
    );
    assert!(s.instruments[1].held > 0, "the grasp slipped at 5 mm");
    assert!(s.instruments[1].force.z < -0.01, "held tissue pulls the jaws down: {}", s.instruments[1].force);
    // Open: released, the pull goes.
    p.apply(Command::StopScript).unwrap();
    p.apply(Command::SetPose { role: InstrumentRole::Grasper, pose: TrocarPose { jaw: 0.8, ..lifted } }).unwrap();
    for _ in 0..5 {
        p.step().unwrap();
    }
    let s = p.snapshot(1.0, false, false);
    assert_eq!(s.instruments[1].held, 0);
}

/// A probe driven far through the organ (its target 80 mm below the top)
/// stops where the tissue pushes back with `MAX_PUSH_FORCE`: the force
/// stays near the limit, every step converges, the tip stays well short of
/// the target, and the probe still withdraws when told to.
#[test]
fn an_instrument_stops_pushing_at_the_force_limit() {
    use keyhole::sim::runtime::MAX_PUSH_FORCE;
    let top = organ_top();
    let law = Physics::law_for(&SceneConfig::default()).unwrap();
    let mut p = Physics::new(&law, manual(top)).unwrap();
    let deep = poses(top, 80.0);
    p.apply(Command::SetPoses(deep)).unwrap();
    let mut peak: f64 = 0.0;
    for _ in 0..1500 {
        p.step().unwrap();
        peak = peak.max(p.snapshot(1.0, false, false).instruments[0].force.length());
    }
    let s = p.snapshot(1.0, false, false);
    let tip = s.instruments[0].pose.tip();
    eprintln!("peak {peak:.1} N, tip {:.1} mm below the top (target 80), last step {:.2} ms", top.z - tip.z, s.step_ms);
    assert!(peak > MAX_PUSH_FORCE, "the probe never reached the limit: {peak} N");
    // One step's advance past the limit at most (the tip moves ≤ 0.5 mm a step).
    assert!(peak < 1.5 * MAX_PUSH_FORCE, "{peak} N");
    assert!(top.z - tip.z < 40.0, "the probe went on: {} mm", top.z - tip.z);
    p.apply(Command::SetPoses(poses(top, -5.0))).unwrap();
    for _ in 0..400 {
        p.step().unwrap();
    }
    let s = p.snapshot(1.0, false, false);
    assert!(s.instruments[0].force.length() < 1e-6, "did not withdraw: {} N", s.instruments[0].force);
}

#[test]
fn reset_returns_to_rest_and_a_new_exercise() {
    let top = organ_top();
    let law = Physics::law_for(&SceneConfig::default()).unwrap();
    let mut p = Physics::new(&law, manual(top)).unwrap();
    let rest = p.snapshot(1.0, false, false).positions;
    p.apply(Command::SetPoses(poses(top, 3.0))).unwrap();
    p.apply(Command::Step(50)).unwrap();
    assert_ne!(p.snapshot(1.0, false, false).positions, rest);
    p.apply(Command::Reset).unwrap();
    let s = p.snapshot(1.0, false, false);
    assert_eq!(s.positions, rest);
    assert_eq!((s.step, s.time), (0, 0.0));
    assert_eq!(s.metrics.elapsed_s, 0.0);
    // Bad poses are refused.
    let bad = TrocarPose { direction: DVec3::ZERO, ..poses(top, 0.0)[0] };
    assert!(p.apply(Command::SetPose { role: InstrumentRole::Probe, pose: bad }).is_err());
    let bad_jaw = Command::SetJaw { role: InstrumentRole::Grasper, jaw: f64::NAN };
    assert!(p.apply(bad_jaw).is_err());
}

/// The over-stress metric on the real scene: with the damage tension set
/// below what a 4 mm press produces, each press-and-release is one episode,
/// however many steps the tension ratio spends above 1.
#[test]
fn each_press_past_the_damage_tension_is_one_over_stress_episode() {
    let top = organ_top();
    let law = Physics::law_for(&SceneConfig::default()).unwrap();
    let mut p = Physics::new(&law, manual(top)).unwrap();
    let start = poses(top, -1.0);
    // Press 5 mm beyond the start (to 4 mm) and back, twice, 0.3 s each.
    p.apply(Command::Script(Script::probe_press(start, 5.0, 0.3, 2))).unwrap();
    let mut peak_tension = 0.0f64;
    for _ in 0..75 {
        p.step().unwrap();
        let s = p.snapshot(1.0, false, false);
        peak_tension = peak_tension.max(s.max_tension_ratio * s.damage_tension);
    }
    // Damage tension at 70 % of the first press's peak tension: the ratio
    // goes above 1 near the bottom of each press and well below 0.9 between.
    p.apply(Command::Reset).unwrap();
    p.apply(Command::SetDamageTension(0.7 * peak_tension)).unwrap();
    p.apply(Command::Script(Script::probe_press(start, 5.0, 0.3, 2))).unwrap();
    let mut above = 0;
    for _ in 0..300 {
        p.step().unwrap();
        above += usize::from(p.snapshot(1.0, false, false).max_tension_ratio > 1.0);
    }
    p.apply(Command::SetIdealPath { index: 0, mm: 20.0 }).unwrap();
    assert!(p.apply(Command::SetIdealPath { index: 0, mm: -1.0 }).is_err());
    let r = p.exercise().report();
    // Two 5 mm presses in and out: 20 mm of probe path, less the first
    // step's 0.07 mm (the exercise's first sample is the end of step one).
    let first_step = 5.0 / 0.15 * 0.002;
    assert!(
        (r.instruments[0].path_length_mm - (20.0 - first_step)).abs() < 1e-6,
        "{}",
        r.instruments[0].path_length_mm
    );
    assert!((r.instruments[0].economy_of_motion.unwrap() - 1.0).abs() < 1e-6);
    eprintln!(
        "peak tension {peak_tension:.4} N/mm; {above} steps above the damage tension, {} episodes, peak ratio {:.2}",
        r.over_stress_events, r.peak_tension_ratio
    );
    assert!(above > 4, "the ratio was above 1 for only {above} steps");
    assert_eq!(r.over_stress_events, 2);
    assert!(r.peak_tension_ratio > 1.2 && r.peak_tension_ratio < 1.6, "{}", r.peak_tension_ratio);
    assert!(p.apply(Command::SetDamageTension(0.0)).is_err());
    // An explicit damage tension survives preset edits until the preset's is asked for.
    p.apply(Command::SetParameter { parameter: Parameter::CapsuleMu, value: 0.05 }).unwrap();
    p.step().unwrap();
    assert_eq!(p.damage_tension(), 0.7 * peak_tension);
    p.apply(Command::UsePresetDamageTension).unwrap();
    let own = keyhole::io::preset::bundled::damage_tension(p.preset()).unwrap();
    assert!((p.damage_tension() - own).abs() < 1e-9 * own);
    // The damage tension in force is part of the preset the panel saves...
    p.apply(Command::SetDamageTension(0.3)).unwrap();
    assert_eq!(p.preset().capsule.damage_tension, Some(0.3));
    p.apply(Command::UsePresetDamageTension).unwrap();
    assert_eq!(p.preset().capsule.damage_tension, None, "the default preset names none");
    // ...and a preset that names one is taken at its word, even after edits.
    let mut named = p.preset().clone();
    named.capsule.damage_tension = Some(0.25);
    p.apply(Command::SetPreset(Box::new(named))).unwrap();
    p.step().unwrap();
    assert_eq!(p.damage_tension(), 0.25);
    p.apply(Command::SetParameter { parameter: Parameter::CapsuleMu, value: 0.06 }).unwrap();
    p.step().unwrap();
    assert_eq!(p.damage_tension(), 0.25);
    p.apply(Command::SetDamageTension(0.4)).unwrap();
    p.apply(Command::UsePresetDamageTension).unwrap();
    assert_eq!((p.damage_tension(), p.preset().capsule.damage_tension), (0.25, Some(0.25)));
    let mut bad = p.preset().clone();
    bad.capsule.damage_tension = Some(-1.0);
    let err = p.apply(Command::SetPreset(Box::new(bad))).unwrap_err().to_string();
    assert!(err.contains("damage_tension_N_per_mm"), "{err}");
}

/// An engine failure (here: Newton allowed one iteration, so a press cannot
/// converge) is no panic: the step is undone, the thread pauses and the
/// snapshot says what happened; a reset recovers.
#[test]
fn engine_errors_arrive_in_the_snapshot_and_pause_the_thread() {
    use keyhole::engine::solver::NewtonOptions;
    let top = organ_top();
    let config = SceneConfig { newton: NewtonOptions { force_tol: 1e-9, max_iterations: 1 }, ..manual(top) };
    let rt = Runtime::start(config).unwrap();
    let rest = rt.snapshot().positions.clone();
    rt.send(Command::SetPoses(poses(top, 6.0))).unwrap();
    rt.send(Command::Step(5)).unwrap();
    let t0 = Instant::now();
    let s = loop {
        let s = rt.snapshot();
        if s.error.is_some() {
            break s;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no error reported (step {})", s.step);
        std::thread::sleep(Duration::from_millis(5));
    };
    let msg = s.error.clone().unwrap();
    eprintln!("{msg}");
    assert!(msg.contains("failed and was undone"), "{msg}");
    assert!(s.paused);
    // The probe moves in at the runtime's tip-speed limit: the first steps
    // (from 1 mm above the top) touch nothing and pass; the first step in
    // contact fails, and undoing it leaves the organ at rest.
    assert!(s.step < 5, "the thread went on after the failure: step {}", s.step);
    assert_eq!(s.positions, rest, "the failed step was not undone");
    rt.send(Command::Reset).unwrap();
    rt.send(Command::Step(3)).unwrap();
    let s = wait_for(&rt, 3);
    assert!(s.error.is_none(), "{:?}", s.error);
    rt.shutdown().unwrap();
}

/// A runtime started on an organ the caller already built (the window
/// builds it once for its layout) is the scene `start` builds itself: the
/// same surface, the same start poses, and it steps alike.
#[test]
fn a_prebuilt_organ_gives_the_same_scene() {
    let top = organ_top();
    let config = manual(top);
    let organ = config.build_organ().unwrap();
    let a = Runtime::start(config.clone()).unwrap();
    let b = Runtime::start_with_organ(config, organ).unwrap();
    assert_eq!(a.surface().rest, b.surface().rest);
    assert_eq!(a.surface().triangles, b.surface().triangles);
    assert_eq!(a.info().initial_poses, b.info().initial_poses);
    for rt in [&a, &b] {
        rt.send(Command::Step(5)).unwrap();
    }
    let (sa, sb) = (wait_for(&a, 5), wait_for(&b, 5));
    assert_eq!(sa.instruments.map(|i| i.pose), sb.instruments.map(|i| i.pose));
}
