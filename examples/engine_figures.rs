//! Prints the real-time engine's figures: steps per second of the spleen
//! scene (dt = 2 ms, a ball probe oscillating in contact) at three
//! resolutions, with the per-step convergence reached, and the accuracy of
//! the clamped-patch indentation against the axisymmetric solver at three
//! mesh resolutions. Run: `cargo run --release --example engine_figures`.

use glam::DVec3;
use keyhole::instrument::{instrument_set, Instrument, TipShape, TrocarPose};
use keyhole::material::FungDemiray;
use keyhole::membrane::{Geometry, IndentationSolver, SolverOptions};
use keyhole::scene::patch::indent_stuck;
use keyhole::scene::spleen::{self, Attachment, Organ};
use keyhole::tissue::interior::Demiray3d;
use keyhole::tissue::solver::NewtonOptions;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let capsule = FungDemiray::new(0.174839, 2.68764)?;
    let interior = Demiray3d::spleen_default();
    let attachment = Attachment::default();
    let dt = 0.002;
    let steps = 500;
    let opts = NewtonOptions { force_tol: 1e-6, max_iterations: 30 };
    println!(
        "spleen scene, dt = {dt} s, ball probe (r = 10 mm) oscillating 2 ± 1.5 mm at 1 Hz, Newton to {:.0e} N",
        opts.force_tol
    );
    println!(
        "{:>8} {:>7} {:>9} {:>7} {:>10} {:>9} {:>9} {:>12} {:>9}",
        "spacing", "nodes", "capsule_v", "tets", "steps/s", "newton/st", "factor/st", "max_resid_N", "contacts"
    );
    for spacing in [10.0, 8.0, 6.0] {
        let organ = Organ::bundled_spleen(5, spacing, attachment)?;
        let rest = organ.tets.vertices.clone();
        let top = organ.top_node_near(0.0, 0.0, spacing).ok_or("no top node")?;
        let p = DVec3::from_array(rest[top]);
        let probe_at =
            |depth: f64| Instrument { shape: TipShape::BallProbe { radius: 10.0 }, pose: TrocarPose::above(p, depth) };
        let set = instrument_set(vec![probe_at(2.0)]);
        let k = spleen::contact_stiffness(&capsule);
        let mut sys = spleen::system(&organ, &capsule, interior, attachment, set.clone(), k, None, vec![])?;
        let mut x = rest.clone();
        sys.equilibrate(&mut x, NewtonOptions { force_tol: 1e-6, max_iterations: 100 })?;
        let mut v = vec![[0.0; 3]; x.len()];
        let (mut iterations, mut worst) = (0usize, 0.0f64);
        let factorisations = sys.factorisations();
        let started = Instant::now();
        for s in 0..steps {
            let t = (s + 1) as f64 * dt;
            *set.write().map_err(|_| "instrument lock")? =
                vec![probe_at(2.0 + 1.5 * (2.0 * std::f64::consts::PI * t).sin())];
            let r = sys.step(&mut x, &mut v, &organ.mass, dt, [0.0; 3], 5.0, opts)?;
            iterations += r.iterations;
            worst = worst.max(r.residual);
        }
        let elapsed = started.elapsed().as_secs_f64();
        let contacts =
            keyhole::instrument::Contact { instruments: set, nodes: organ.surface_nodes.clone(), stiffness: k }
                .reactions(&x)[0]
                .contacts;
        println!(
            "{:>6.1}mm {:>7} {:>9} {:>7} {:>10.1} {:>9.2} {:>9.3} {:>12.2e} {:>9}",
            spacing,
            x.len(),
            organ.surface_nodes.len(),
            organ.tets.tets.len(),
            steps as f64 / elapsed,
            iterations as f64 / steps as f64,
            (sys.factorisations() - factorisations) as f64 / steps as f64,
            worst,
            contacts
        );
    }

    println!();
    println!("clamped-patch indentation (stuck contact) vs the axisymmetric solver, d = 0.5 … 16 mm");
    println!("{:>10} {:>7} {:>16} {:>12}", "resolution", "nodes", "worst_err_6-16mm", "solve_s");
    let law = FungDemiray::new(0.041384, 0.91093)?;
    let depths: Vec<f64> = (1..=32).map(|i| 0.5 * i as f64).collect();
    let reference = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::default())?.solve_curve(&depths)?;
    for resolution in [24, 40, 64] {
        let started = Instant::now();
        let run = indent_stuck(&law, Geometry::SEED_RIG, resolution, &depths, &[])?;
        let secs = started.elapsed().as_secs_f64();
        let worst = run
            .points
            .iter()
            .zip(&reference)
            .filter(|(p, _)| p.depth >= 6.0)
            .map(|(p, r)| ((p.force - r.force) / r.force).abs())
            .fold(0.0, f64::max);
        println!("{:>10} {:>7} {:>16.3e} {:>12.3}", resolution, run.mesh.vertices.len(), worst, secs);
    }
    Ok(())
}
