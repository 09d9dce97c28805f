//! Figures of the simulator's physics thread (`keyhole::sim::runtime`), printed:
//! the cost of a step with everything the runtime adds (tension field,
//! metrics, snapshot), of a live capsule edit and of an interior edit (a
//! rebuild of the force fields), the tension ratio a probe reaches, and the
//! real-time factor the thread achieves on its own.
//!
//! `cargo run --release --example runtime_figures`

use keyhole::io::preset::bundled::Parameter;
use keyhole::sim::instrument::TrocarPose;
use keyhole::sim::runtime::{top_of, Command, Pacing, Physics, Runtime, SceneConfig, Script};
use std::time::{Duration, Instant};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let organ = keyhole::sim::spleen::OrganBody::bundled_spleen(4, 8.0, Default::default())?;
    let top = top_of(&organ);
    let park = TrocarPose::above(top + glam::DVec3::new(60.0, 0.0, 40.0), 0.0);
    let start = [TrocarPose::above(top, -1.0), park];
    let config = SceneConfig { pacing: Pacing::Manual, poses: Some(start), ..Default::default() };
    let law = Physics::law_for(&config)?;
    let t = Instant::now();
    let mut p = Physics::new(&law, config.clone())?;
    let info = p.info();
    println!(
        "scene: {} nodes, {} tets, {} capsule triangles; built in {:.0} ms (incl. damage tension {:.4} N/mm)",
        info.nodes,
        info.tetrahedra,
        p.surface().triangles.len(),
        t.elapsed().as_secs_f64() * 1e3,
        p.damage_tension()
    );

    // A probe pressed to 2, 4, 6, 8 mm (0.1 s ramps, 0.1 s holds).
    let mut keys = vec![(0.0, start)];
    for (k, depth) in [2.0, 4.0, 6.0, 8.0].into_iter().enumerate() {
        let t0 = 0.2 * k as f64;
        keys.push((t0 + 0.1, [TrocarPose::above(top, depth), park]));
        keys.push((t0 + 0.2, [TrocarPose::above(top, depth), park]));
    }
    p.apply(Command::Script(Script { keys }))?;
    let mut step_ms = vec![];
    for s in 1..=400 {
        let t = Instant::now();
        p.step()?;
        step_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let snap = p.snapshot(1.0, false, false);
        if s % 100 == 0 {
            println!(
                "probe at {:.0} mm: force {:.3} N, {} contacts, max tension ratio {:.3}",
                (s / 100) as f64 * 2.0,
                snap.instruments[0].force.z,
                snap.instruments[0].contacts,
                snap.max_tension_ratio
            );
        }
    }
    step_ms.sort_by(f64::total_cmp);
    println!(
        "step (engine + tension field + metrics): median {:.2} ms, 90th percentile {:.2} ms ({:.0} steps/s at the median)",
        step_ms[step_ms.len() / 2],
        step_ms[step_ms.len() * 9 / 10],
        1e3 / step_ms[step_ms.len() / 2]
    );

    let timed_step = |p: &mut Physics| -> Result<f64, Box<dyn std::error::Error>> {
        let t = Instant::now();
        p.step()?;
        Ok(t.elapsed().as_secs_f64() * 1e3)
    };
    let plain = timed_step(&mut p)?;
    p.apply(Command::SetParameter { parameter: Parameter::CapsuleMu, value: 0.05 })?;
    let after_mu = timed_step(&mut p)?;
    p.apply(Command::SetParameter { parameter: Parameter::CapsuleShape, value: 1.2 })?;
    let after_shape = timed_step(&mut p)?;
    p.apply(Command::SetParameter { parameter: Parameter::InteriorMu, value: 0.0025 })?;
    let after_interior = timed_step(&mut p)?;
    println!(
        "live edits, the next step: none {plain:.1} ms; capsule mu {after_mu:.1} ms; capsule gamma {after_shape:.1} ms \
         (damage tension re-solved); interior mu {after_interior:.1} ms (force fields rebuilt)"
    );
    let t = Instant::now();
    let snap = p.snapshot(1.0, false, false);
    println!(
        "snapshot ({} vertices, {} triangle ratios): {:.3} ms",
        snap.positions.len(),
        snap.tension_ratio.len(),
        t.elapsed().as_secs_f64() * 1e3
    );

    // The thread in real time, probe pressing in and out: first at the
    // fixed 2 ms step, then with the step ladder (the simulator's default),
    // which lengthens the step while the machine cannot keep real time.
    let seconds: u64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(6);
    let mut last_exercise = None;
    for (label, max_dt) in [("fixed 2 ms step", config.dt), ("step ladder", SceneConfig::default().max_dt)] {
        let rt =
            Runtime::start(SceneConfig { pacing: Pacing::RealTime, poses: Some(start), max_dt, ..config.clone() })?;
        rt.send(Command::Script(Script::probe_press(start, 5.0, 1.0, 3)))?;
        let (mut t_prev, mut wall_prev) = (0.0, Instant::now());
        let t0 = Instant::now();
        let mut late = vec![];
        for _ in 0..seconds {
            std::thread::sleep(Duration::from_secs(1));
            let s = rt.snapshot();
            let (now, wall) = (s.time, wall_prev.elapsed().as_secs_f64());
            let rtf = (now - t_prev) / wall;
            (t_prev, wall_prev) = (now, Instant::now());
            if t0.elapsed().as_secs_f64() > 2.5 {
                late.push(rtf);
            }
            println!(
                "thread ({label}): t = {:.2} s, {} steps, real-time factor over the last second {rtf:.2}, step {:.1} ms, last step {:.2} ms",
                s.time,
                s.step,
                s.dt * 1e3,
                s.step_ms
            );
        }
        let mean = late.iter().sum::<f64>() / late.len().max(1) as f64;
        println!("thread ({label}): real-time factor after the first 2.5 s: mean {mean:.2}");
        last_exercise = Some(rt.shutdown()?);
    }
    let ex = last_exercise.expect("ran");
    let r = ex.report();
    println!(
        "exercise: {:.2} s, probe path {:.1} mm (economy {:.2}), max force {:.3} N, {} over-stress events",
        r.elapsed_s,
        r.instruments[0].path_length_mm,
        r.instruments[0].economy_of_motion.unwrap_or(0.0),
        r.instruments[0].max_force_n,
        r.over_stress_events
    );
    Ok(())
}
