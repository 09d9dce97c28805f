//! The real-time engine's closed, liquid-filled capsule against the seed
//! papers' two capsule problems: squeezed between rapier3d plates (seed 001,
//! against the axisymmetric solver of `membrane::compression`, itself checked
//! against the reference data in tests/compression.rs) and in simple shear
//! flow (seed 002, against the first-order ellipsoid of `shear`).

mod common;

use keyhole::mechanics::material::{MooneyRivlin, NeoHookean};
use keyhole::mechanics::membrane::compression::{
    CompressionOptions, CompressionSolution, CompressionSolver, RestCapsule,
};
use keyhole::rigs::plates::{PlateOptions, PlatePoint, PlateScene};
use keyhole::rigs::shear_flow::{deform_in_shear, ShearFlowOptions};

/// The engine's squeezed capsule (prestretch `prestretch` when made) against
/// the axisymmetric solution at the same approaches: force and lateral
/// extension within 3 %, pressure within 5 %, the plates balanced, the
/// volume held and no plate penetrated.
fn check_against_axi(prestretch: f64, points: &[PlatePoint], reference: &[CompressionSolution]) {
    assert_eq!(points.len(), reference.len());
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    for (p, r) in points.iter().zip(reference) {
        eprintln!(
            "λs {prestretch}, α {:.2}: F {:.5} (axi {:.5}, {:+.2} %), lower plate {:.5}; ρ̄/r0 {:.5} (axi {:.5}, {:+.2} %; \
             ρ̄/(r0 λs) {:.4}); P {:.5} (axi {:.5}, {:+.2} %); {} contact nodes, penetration {:.1e}, {} pressure iterations",
            p.alpha,
            p.force,
            r.force,
            100.0 * (p.force / r.force - 1.0),
            p.force_lower,
            p.lateral_extension,
            r.lateral_extension,
            100.0 * (p.lateral_extension / r.lateral_extension - 1.0),
            p.lateral_extension / prestretch,
            p.pressure,
            r.pressure,
            100.0 * (p.pressure / r.pressure - 1.0),
            p.contact_nodes,
            p.penetration,
            p.pressure_iterations,
        );
        assert!((p.alpha - r.alpha).abs() < 1e-12);
        assert!(rel(p.force, r.force) < 0.03, "force at α {}", r.alpha);
        assert!(rel(p.lateral_extension, r.lateral_extension) < 0.03, "ρ̄ at α {}", r.alpha);
        assert!(rel(p.pressure, r.pressure) < 0.05, "pressure at α {}", r.alpha);
        assert!(rel(p.force_lower, p.force) < 1e-6, "the two plates balance");
        assert!(p.volume_error < 1e-7);
        assert!(p.penetration < 1e-3);
    }
}

/// Force and lateral extension within 3 % at α = 0.25 and 0.40 (λs = 1,
/// Mooney–Rivlin β = 0.1, the paper's law). α = 0.25 stands for the issue's
/// 20 %: with λs = 1 no wrinkle-free axisymmetric state exists below
/// α ≈ 0.206 (see `membrane::compression`), so there is nothing to compare
/// with at 20 % (the literal 20 % is checked in Table I's configuration,
/// λs = 1.1, by the next test). For the same reason the engine cannot squeeze
/// the unstressed capsule from first contact (its path would cross the
/// wrinkled range, where a membrane without bending stiffness has no
/// equilibrium to converge to): it squeezes a capsule inflated by 10 % to
/// the plate gap of α = 0.25, deflates it to λs = 1 between the plates, then
/// squeezes on to 0.40. The internal pressure (the volume multiplier) is
/// compared too.
#[test]
fn squeezed_capsule_matches_the_axisymmetric_solution() {
    let law = MooneyRivlin::new(1.0, 0.1).unwrap();
    let axi = CompressionSolver::new(&law, RestCapsule::new(1.0, 1.0).unwrap(), CompressionOptions::default()).unwrap();
    let reference = axi.solve_curve(&[0.25, 0.40]).unwrap();
    let t = std::time::Instant::now();
    let inflated = 1.1;
    let options = PlateOptions { subdivisions: 3, max_step: 0.1, ..Default::default() };
    let mut scene = PlateScene::new(&law, 1.0, inflated, options).unwrap();
    scene.squeeze_to(1.0 - 0.75 / inflated).unwrap();
    let first = scene.set_prestretch(1.0, 2).unwrap();
    assert!((first.alpha - 0.25).abs() < 1e-12);
    let second = scene.squeeze_to(0.40).unwrap();
    check_against_axi(1.0, &[first, second], &reference);
    eprintln!("{:.1} s", t.elapsed().as_secs_f64());
}

/// The 20 % and 40 % literally, in seed 001 Table I's configuration:
/// a capsule pre-inflated by λs = 1.1 (which reproduces Table I within
/// 0.11 %, see `membrane::compression`), Mooney–Rivlin β = 0.1. Force and
/// lateral extension within 3 % of the axisymmetric solution with the same
/// prestretch, pressure within 5 %. The pre-inflated capsule is taut from
/// first contact, so the engine squeezes it straight from α = 0.
#[test]
fn table_one_capsule_matches_the_axisymmetric_solution_at_20_and_40_percent() {
    let law = MooneyRivlin::new(1.0, 0.1).unwrap();
    let inflated = 1.1;
    let axi =
        CompressionSolver::new(&law, RestCapsule::new(1.0, inflated).unwrap(), CompressionOptions::default()).unwrap();
    let reference = axi.solve_curve(&[0.20, 0.40]).unwrap();
    let t = std::time::Instant::now();
    let options = PlateOptions { subdivisions: 3, max_step: 0.1, ..Default::default() };
    let mut scene = PlateScene::new(&law, 1.0, inflated, options).unwrap();
    let first = scene.squeeze_to(0.20).unwrap();
    let second = scene.squeeze_to(0.40).unwrap();
    check_against_axi(inflated, &[first, second], &reference);
    eprintln!("{:.1} s", t.elapsed().as_secs_f64());
}

/// Taylor deformation within 5 % of 25ε/4 and orientation within 2° of 45°
/// at ε = 0.005 and 0.01 (neo-Hookean; the load is scaled with the law's
/// small-strain Eh = 3μ, the seed's E = 3(Φ + Ψ)). The unstressed capsule is
/// reached by extrapolation from slightly pre-inflated ones
/// (`scene::shear_flow`, "Prestress"); each sample must itself be an
/// ellipsoid at 45° and the samples must approach 25ε/4 monotonically.
#[test]
fn capsule_in_shear_flow_takes_the_first_order_ellipsoid() {
    let law = NeoHookean::new(1.0).unwrap();
    for eps in [0.005, 0.01] {
        let t = std::time::Instant::now();
        let r = deform_in_shear(&law, 1.0, eps, ShearFlowOptions::default()).unwrap();
        let d1 = 25.0 * eps / 4.0;
        for (ls, s) in &r.samples {
            eprintln!(
                "ε {eps}, λs {ls}: D/(25ε/4) {:.5}, orientation {:.3}°, misfit {:.1e}, ΔP a/(Eh) {:.2e}, net load {:.1e}",
                s.deformation / d1,
                s.orientation.to_degrees(),
                s.misfit,
                s.pressure,
                s.net_load
            );
            assert!(s.volume_error < 1e-9);
            assert!((s.orientation.to_degrees() - 45.0).abs() < 2.0);
            // An ellipsoid: the l ≤ 2 fit leaves a small fraction of the deformation.
            assert!(s.misfit < 0.2 * s.deformation, "{}", s.misfit);
        }
        let ds: Vec<f64> = r.samples.iter().map(|s| s.1.deformation).collect();
        assert!(ds[0] > ds[1] && ds[1] > ds[2] && ds[0] < d1);
        eprintln!(
            "ε {eps}: unstressed D {:.6} (25ε/4 = {d1:.6}, {:+.2} %), orientation {:.3}°, {:.1} s",
            r.deformation,
            100.0 * (r.deformation / d1 - 1.0),
            r.orientation.to_degrees(),
            t.elapsed().as_secs_f64()
        );
        assert!((r.deformation / d1 - 1.0).abs() < 0.05);
        assert!((r.orientation.to_degrees() - 45.0).abs() < 2.0);
    }
}

/// The same volume constraint on the spleen's capsule: the bundled spleen's
/// closed capsule surface is accepted (closed, outward), encloses exactly the
/// volume of its tetrahedra, and, passed to the organ's system through its
/// `extra` force fields, holds that volume while a probe presses 4 mm in —
/// the multiplier is the pulp pressure that results.
#[test]
fn spleen_capsule_holds_its_volume_under_a_probe() {
    use glam::DVec3;
    use keyhole::engine::interior::Demiray3d;
    use keyhole::engine::solver::{ForceField, NewtonOptions};
    use keyhole::engine::volume::{equilibrate_at_volume, EnclosedVolume};
    use keyhole::sim::instrument::{instrument_set, TrocarPose};
    use keyhole::sim::spleen::{contact_stiffness, system, Attachment, OrganBody};
    let organ = OrganBody::bundled_spleen(4, 8.0, Attachment::default()).unwrap();
    let volume = EnclosedVolume::new(&organ.capsule_mesh()).unwrap();
    let tets: f64 = organ.tets.tets.iter().map(|&t| keyhole::math::tet_volume_of(&organ.tets.vertices, t)).sum();
    eprintln!("spleen: capsule encloses {:.1} mm³, tetrahedra {:.1} mm³", volume.target(), tets);
    assert!((volume.target() / tets - 1.0).abs() < 1e-9);
    let capsule = common::cap1_law();
    let rest = organ.tets.vertices.clone();
    let top = organ.top_node_near(0.0, 0.0, 8.0).unwrap();
    let probe = common::ball_probe(TrocarPose::above(DVec3::from_array(rest[top]), 4.0));
    let k = contact_stiffness(&capsule);
    let extra: Vec<Box<dyn ForceField>> = vec![Box::new(volume.clone())];
    let mut sys = system(
        &organ,
        &capsule,
        Demiray3d::spleen_default(),
        Attachment::default(),
        instrument_set(vec![probe]),
        k,
        None,
        extra,
    )
    .unwrap();
    let mut x = rest.clone();
    let opts = NewtonOptions { force_tol: 1e-7, max_iterations: 200 };
    let solve = equilibrate_at_volume(&mut sys, &volume, &mut x, opts, 1e-4, 1e-8).unwrap();
    let moved = (x[top][2] - rest[top][2]).abs();
    eprintln!(
        "probe 4 mm: pulp pressure {:.3e} N/mm², volume error {:.1e}, top node moved {moved:.2} mm, {} pressure iterations",
        solve.pressure, solve.volume_error, solve.pressure_iterations
    );
    assert!(solve.volume_error < 1e-8 && moved > 1.0);
    assert!(solve.pressure > 0.0, "pressing in raises the pressure");
}
