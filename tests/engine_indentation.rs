//! The finite-element engine against the mechanics core: the clamped-patch
//! probe indentation (stuck contact) reproduces the axisymmetric solver's
//! force, and the error shrinks under mesh refinement.

mod common;

use keyhole::mechanics::material::FungDemiray;
use keyhole::mechanics::membrane::{Geometry, IndentationSolver, SolverOptions};
use keyhole::rigs::patch::{indent_stuck, DEFAULT_RESOLUTION};

fn depths() -> Vec<f64> {
    (1..=32).map(|i| 0.5 * i as f64).collect()
}

/// Worst relative force error over d in [6, 16] mm at a resolution.
fn worst_error(law: &FungDemiray, resolution: usize) -> f64 {
    let d = depths();
    let reference =
        IndentationSolver::new(law, Geometry::SEED_RIG, SolverOptions::default()).unwrap().solve_curve(&d).unwrap();
    let run = indent_stuck(law, Geometry::SEED_RIG, resolution, &d, &[], None).unwrap();
    let mut worst: f64 = 0.0;
    for (m, r) in run.points.iter().zip(&reference) {
        assert!(m.force.is_finite());
        if m.depth >= 6.0 {
            worst = worst.max(((m.force - r.force) / r.force).abs());
        }
    }
    worst
}

#[test]
fn stuck_patch_matches_axisymmetric_solver_and_converges_under_refinement() {
    for (_, mu, gamma, _) in [common::SAMPLES[1], common::SAMPLES[0]] {
        let law = FungDemiray::new(mu, gamma).unwrap();
        let errors: Vec<(usize, f64)> =
            [24, 40, DEFAULT_RESOLUTION].iter().map(|&n| (n, worst_error(&law, n))).collect();
        for (n, e) in &errors {
            eprintln!("mu {mu} gamma {gamma}: resolution {n}: worst relative force error on [6, 16] mm = {e:.3e}");
        }
        assert!(errors[2].1 < 0.03, "default resolution error {:?}", errors);
        assert!(errors[0].1 > errors[1].1 && errors[1].1 > errors[2].1, "no convergence: {errors:?}");
        // Linear triangles: the force error falls like h² (observed order ≈ 2).
        let order = (errors[1].1 / errors[2].1).ln() / (DEFAULT_RESOLUTION as f64 / 40.0).ln();
        eprintln!("observed order {order:.2}");
        assert!((1.5..2.6).contains(&order), "observed order {order}");
    }
}

/// Frictionless sliding contact through parry3d against the stuck boundary
/// condition of the paper: the documented difference a mismatch analysis
/// needs (printed, and bounded here).
#[test]
fn sliding_contact_differs_from_stuck_by_a_documented_amount() {
    use keyhole::rigs::patch::indent_sliding;
    let law = FungDemiray::new(0.041384, 0.91093).unwrap();
    let d: Vec<f64> = (1..=16).map(|i| i as f64).collect();
    let stuck = indent_stuck(&law, Geometry::SEED_RIG, 48, &d, &[], None).unwrap();
    let sliding = indent_sliding(&law, Geometry::SEED_RIG, 48, &d, None).unwrap();
    for (s, l) in stuck.points.iter().zip(&sliding.points) {
        let rel = (l.force - s.force) / s.force;
        eprintln!(
            "d = {:4.1} mm: stuck {:.5} N, sliding {:.5} N, sliding/stuck - 1 = {rel:+.4}",
            s.depth, s.force, l.force
        );
        assert!(l.force.is_finite() && l.force > 0.0);
        // Sliding is softer: the membrane under the face is free to stretch.
        assert!((-0.20..-0.05).contains(&rel), "d = {}: sliding/stuck - 1 = {rel}", s.depth);
    }
}
