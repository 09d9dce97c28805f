//! Unit tests of the compression solver (both formulations) and its fit model.

use super::formulation_a::Unknowns;
use super::multiple_shooting::FREE_SEGMENTS;
use super::*;
use crate::identify::fit::fit_model;
use crate::mechanics::material::{FungDemiray, MooneyRivlin, NeoHookean};
use crate::mechanics::material::{LawKind, MembraneLaw};
use std::f64::consts::PI;

fn mr() -> MooneyRivlin {
    MooneyRivlin::new(1.0, 0.1).unwrap()
}

fn solver<L: MembraneLaw + ?Sized>(law: &L, ls: f64) -> CompressionSolver<'_, L> {
    CompressionSolver::new(law, RestCapsule::new(1.0, ls).unwrap(), CompressionOptions::default()).unwrap()
}

/// Seed 001 Table I (Mooney–Rivlin, β = 0.1, λs = 1). Our 40 % value is
/// 1.8 % below the paper's 1.150 and the paper's 20 % state does not exist
/// as a wrinkle-free membrane: the meridional tension at the contact edge
/// falls to zero at α = 0.2061 (reference solver; ours reaches 0.21 and
/// has no state at 0.20). The reference solver agrees with our values, and
/// tests/compression.rs finds that Table I is a capsule pre-inflated by
/// λs = 1.1 (`docs/models/compression.md` § Table I). The assertions pin our λs = 1 values.
#[test]
fn table_one_lateral_extension() {
    let law = mr();
    let s = solver(&law, 1.0);
    let sol = s.solve(0.4).unwrap();
    let paper = 1.150;
    eprintln!(
        "Table I, α = 40 %: ρ̄/r0 = {:.5} (paper {paper}; {:+.2} %)",
        sol.lateral_extension,
        100.0 * (sol.lateral_extension / paper - 1.0)
    );
    assert!((sol.lateral_extension / paper - 1.0).abs() < 0.02);
    assert!((sol.lateral_extension - 1.12952).abs() < 1e-4, "{}", sol.lateral_extension);
    let near = s.solve(0.25).unwrap();
    eprintln!("α = 25 %: ρ̄/r0 = {:.5} (paper at 20 %: 1.045)", near.lateral_extension);
    assert!(near.lateral_extension > 1.0 && near.lateral_extension < 1.045);
    let low = s.solve(0.2);
    eprintln!("α = 20 %: {low:?}");
    assert!(matches!(low, Err(CompressionError::NoConvergence { .. })), "{low:?}");
}

/// Where the single shot converges (α = 0.3, λs = 1), the
/// multiple-shooting fallback started from a perturbed guess finds the
/// same unknowns and outputs, and its segments join continuously.
#[test]
fn multiple_shooting_agrees_with_the_single_shot() {
    let law = mr();
    let s = solver(&law, 1.0);
    let single = s.solve(0.3).unwrap();
    let q = s
        .scale(
            0.3,
            Unknowns {
                pole_stretch: single.pole_stretch,
                contact_angle: single.contact_angle,
                pressure: single.pressure,
            },
        )
        .unwrap();
    let guess = [q[0] * 1.01, q[1] * 0.99, q[2] * 1.01];
    let (shot, iterations, residual) = s.newton_multiple(0.3, guess).unwrap();
    let z = s.multiple_guess(0.3, shot.q).unwrap();
    assert_eq!(z.len(), 3 + 6 * (FREE_SEGMENTS - 1));
    let multiple = s.solution(shot, iterations, residual).unwrap();
    eprintln!("multiple shooting at α = 0.3: {iterations} iterations, residual {residual:.1e}");
    for (a, b) in [
        (multiple.force, single.force),
        (multiple.pressure, single.pressure),
        (multiple.lateral_extension, single.lateral_extension),
        (multiple.contact_angle, single.contact_angle),
    ] {
        assert!((a / b - 1.0).abs() < 1e-9, "{a} vs {b}");
    }
    assert!(residual < 1e-9);
}

#[test]
fn converges_under_tolerance() {
    let law = mr();
    let reference = solver(&law, 1.0).solve(0.45).unwrap();
    let mut prev = f64::INFINITY;
    for &rtol in &[1e-9, 1e-10, 1e-11] {
        let s = CompressionSolver::new(&law, RestCapsule::new(1.0, 1.0).unwrap(), CompressionOptions::with_rtol(rtol))
            .unwrap();
        let sol = s.solve(0.45).unwrap();
        let err = ((sol.force - reference.force) / reference.force)
            .abs()
            .max(((sol.lateral_extension - reference.lateral_extension) / reference.lateral_extension).abs());
        eprintln!("rtol {rtol:e}: relative error {err:.3e}");
        assert!(err < 1e4 * rtol.max(1e-12) && err <= prev.max(1e-9), "rtol {rtol}: {err}");
        prev = err;
    }
}

#[test]
fn second_formulation_agrees() {
    let law = mr();
    let nh = NeoHookean::new(1.0).unwrap();
    let cases: Vec<(&dyn MembraneLaw, f64, f64)> = vec![(&law, 1.0, 0.3), (&law, 1.0, 0.58), (&nh, 1.2, 0.15)];
    for (l, ls, alpha) in cases {
        let s = solver(l, ls);
        let a = s.solve(alpha).unwrap();
        let b = s.solve_alternative(&a).unwrap();
        let rel = |x: f64, y: f64| ((x - y) / y).abs();
        let worst = [
            rel(b.force, a.force),
            rel(b.pressure, a.pressure),
            rel(b.lateral_extension, a.lateral_extension),
            rel(b.contact_angle, a.contact_angle),
            rel(b.contact_radius, a.contact_radius),
            rel(b.pole_stretch, a.pole_stretch),
        ]
        .into_iter()
        .fold(0.0f64, f64::max);
        eprintln!(
            "{} λs {ls} α {alpha}: F {:.9} vs {:.9}, worst relative difference {worst:.2e}",
            l.name(),
            a.force,
            b.force
        );
        assert!((b.alpha - alpha).abs() < 1e-9);
        assert!(worst < 1e-5, "{worst}");
    }
}

/// Virtual work: with an incompressible content the plates' work is the
/// only work done, so `F = dE/d(2η̄)`, i.e. `F/(μ r0) = (1/(2λs)) dÊ/dα`
/// with `Ê = 4π ∫ w sin ψ dψ / μ` (both halves). An exact identity of the
/// equilibrium, independent of the shooting.
#[test]
fn force_is_the_derivative_of_the_stored_energy() {
    let law = mr();
    let s = solver(&law, 1.0);
    let energy = |sol: &CompressionSolution| {
        let pts = s.profile(sol, 600, 2400).unwrap();
        let mut e = 0.0;
        let f = |p: &CompressionProfilePoint| law.energy(p.lambda1, p.lambda2).unwrap() * p.psi.sin();
        for w in pts.windows(2) {
            e += 0.5 * (f(&w[0]) + f(&w[1])) * (w[1].psi - w[0].psi);
        }
        4.0 * PI * e
    };
    let (a, h) = (0.45, 1e-3);
    let sols = s.solve_curve(&[a - h, a, a + h]).unwrap();
    let dw = (energy(&sols[2]) - energy(&sols[0])) / (2.0 * h) / 2.0;
    eprintln!("α {a}: F/(μ r0) = {:.7}, virtual work {:.7}", sols[1].force, dw);
    assert!((dw / sols[1].force - 1.0).abs() < 1e-4);
    // Global equilibrium of the upper half.
    assert!(sols[1].equilibrium_defect < 1e-9 * sols[1].force);
}

/// Small-approach limit (pre-inflated capsule): the solution tends to the
/// inflated sphere — pressure to Laplace's `P0 r0/μ = 2t(λs, λs)/λs²`,
/// pole stretch and equatorial radius to `λs`, `Γ → 0` — with corrections
/// linear in `α` (checked by the ratio of the deviations at `α` and `2α`),
/// and the contact-disc identity `F = P π ρc²`.
#[test]
fn small_approach_limit_is_the_inflated_sphere() {
    let law = NeoHookean::new(1.0).unwrap();
    let ls = 1.3;
    let s = solver(&law, ls);
    let p0 = 2.0 * law.tensions(ls, ls).unwrap().t1 / (ls * ls);
    let sols = s.solve_curve(&[1e-3, 2e-3]).unwrap();
    for x in &sols {
        eprintln!(
            "α {}: P {:.8} (P0 {p0:.8}), λ0 {:.6}, ρ̄ {:.6}, Γ {:.5}",
            x.alpha, x.pressure, x.pole_stretch, x.lateral_extension, x.contact_angle
        );
        assert!((x.pressure / p0 - 1.0).abs() < 10.0 * x.alpha);
        assert!((x.pole_stretch / ls - 1.0).abs() < 10.0 * x.alpha);
        assert!((x.lateral_extension / ls - 1.0).abs() < 10.0 * x.alpha);
        assert!(x.contact_angle < 0.05);
        assert!((x.force - PI * x.pressure * x.contact_radius.powi(2)).abs() < 1e-14);
    }
    let ratio = (sols[1].pressure - p0) / (sols[0].pressure - p0);
    eprintln!("(P − P0) ratio at 2α vs α: {ratio:.3}");
    assert!((ratio - 2.0).abs() < 0.2, "{ratio}");
}

#[test]
fn volume_is_conserved() {
    let law = mr();
    let s = solver(&law, 1.0);
    for alpha in [0.3, 0.55] {
        let sol = s.solve(alpha).unwrap();
        assert!((sol.volume_ratio - 1.0).abs() < 1e-9);
        // Independent quadrature of the profile: V/2 = ∫ π ρ² |dη|.
        let pts = s.profile(&sol, 3, 4000).unwrap();
        let free: Vec<&CompressionProfilePoint> = pts.iter().filter(|p| !p.in_contact).collect();
        let mut v = 0.0;
        for w in free.windows(2) {
            v += PI * 0.5 * (w[0].rho.powi(2) + w[1].rho.powi(2)) * (w[0].eta - w[1].eta);
        }
        let v0 = 2.0 / 3.0 * PI;
        eprintln!("α {alpha}: half volume {v:.8} vs {v0:.8}");
        assert!((v / v0 - 1.0).abs() < 1e-6);
    }
}

/// Seed 001 Section IV B–C: the burst state (α = 58 %) of the 65 µm capsule.
/// With the modulus their force fit determined (C1 = 16.08 MPa, h = 2 µm,
/// μ = 2C1h = 64.3 N/m) we get T2 ≈ 0.64 N/cm at the equator (paper ≈ 1.04)
/// and P ≈ 3.1 MPa (paper ≈ 26 kPa); with E = 2.69 MPa converted correctly
/// (E = 6C1(1 + β)) the modulus is 39× smaller and so are P and T. The
/// paper's two numbers are not mutually consistent (their ratio P r0/T2 =
/// 0.008 against 1.58 here; membrane equilibrium at the equator forces it
/// to be of order ρ̄/r0 ≈ 1) so no single modulus reproduces both. We
/// assert our self-consistent values and that the tension is within a
/// factor of two of the paper's (the pressure cannot be).
#[test]
fn paper_capsule_at_burst() {
    let law = mr();
    let s = solver(&law, 1.0);
    let sol = s.solve(0.58).unwrap();
    let r0 = RestCapsule::LIU_1996.radius;
    let h = 2e-6;
    let mu_fit = 2.0 * 16.08e6 * h;
    let mu_e = modulus_for_young(LawKind::MooneyRivlin, &[0.1], 2.69e6, h).unwrap();
    for (name, mu) in [("C1 = 16.08 MPa (their fit)", mu_fit), ("E = 2.69 MPa, E = 6C1(1+β)", mu_e)] {
        eprintln!(
            "{name}: μ = {mu:.3} N/m, P = {:.4} kPa, T2(equator) = {:.4} N/cm, T1 = {:.4} N/cm, F = {:.4} mN, ρc = {:.2} µm",
            sol.pressure_pascal(mu, r0) / 1e3,
            sol.equator_t2 * mu / 100.0,
            sol.equator_t1 * mu / 100.0,
            sol.force_newton(mu, r0) * 1e3,
            sol.contact_radius_m(r0) * 1e6
        );
    }
    eprintln!(
        "dimensionless: P r0/μ = {:.5}, T2/μ = {:.5}, y = F/(C1 h r0) = {:.4}",
        sol.pressure,
        sol.equator_t2,
        sol.liu_force()
    );
    assert!((mu_fit / mu_e - 39.45).abs() < 0.1);
    let t2 = sol.equator_t2 * mu_fit / 100.0;
    assert!(t2 > 0.5 * 1.04 && t2 < 2.0 * 1.04, "{t2}");
    // T2 > T1 everywhere on the free surface and tensions rise towards the
    // equator (Fig. 9).
    let pts = s.profile(&sol, 5, 40).unwrap();
    assert!(pts.iter().filter(|p| !p.in_contact).all(|p| p.tension2 > p.tension1));
    assert!(sol.equator_t2 > pts[10].tension2);
    // Equator equilibrium: P ρ̄ ≥ T2 (normal equilibrium with T1 κ1 ≥ 0).
    assert!(sol.pressure * sol.lateral_extension > sol.equator_t2);
}

#[test]
fn all_laws_work() {
    let fd = FungDemiray::new(1.0, 2.0).unwrap();
    let nh = NeoHookean::new(1.0).unwrap();
    let m = mr();
    let laws: [&dyn MembraneLaw; 3] = [&fd, &nh, &m];
    for l in laws {
        let sols = solver(l, 1.0).solve_curve(&[0.3, 0.5]).unwrap();
        eprintln!(
            "{}: F {:.5} {:.5}, ρ̄ {:.5} {:.5}",
            l.name(),
            sols[0].force,
            sols[1].force,
            sols[0].lateral_extension,
            sols[1].lateral_extension
        );
        assert!(sols[1].force > sols[0].force && sols[0].force > 0.0);
        assert!(sols[1].lateral_extension > sols[0].lateral_extension);
    }
}

#[test]
fn bad_input_gives_named_errors() {
    let law = mr();
    let s = solver(&law, 1.0);
    for a in [0.0, -0.1, 1.0, 1.5, f64::NAN] {
        assert!(matches!(s.solve(a), Err(CompressionError::InvalidApproach { .. })), "{a}");
    }
    assert!(matches!(RestCapsule::new(-1.0, 1.0), Err(CompressionError::InvalidCapsule { .. })));
    assert!(matches!(RestCapsule::new(1.0, 0.9), Err(CompressionError::InvalidCapsule { .. })));
    assert!(matches!(
        CompressionSolver::new(&law, RestCapsule::LIU_1996, CompressionOptions::with_rtol(0.5)),
        Err(CompressionError::InvalidTolerance { .. })
    ));
    // Fung–Demiray at a large γ overflows at extreme approach: a named error.
    let stiff = FungDemiray::new(1.0, 60.0).unwrap();
    let r = solver(&stiff, 1.0).solve(0.9);
    eprintln!("{r:?}");
    assert!(matches!(r, Err(CompressionError::NoConvergence { .. }) | Err(CompressionError::Material { .. })));
    let e = s.solve(0.2).unwrap_err();
    assert!(e.to_string().contains("did not converge"), "{e}");
}

#[test]
fn fits_the_modulus_from_a_force_curve() {
    let capsule = RestCapsule::LIU_1996;
    let mu = modulus_for_young(LawKind::NeoHookean, &[], 2.69e6, 2e-6).unwrap();
    let x: Vec<f64> = (0..9).map(|i| 0.26 + 0.04 * i as f64).collect();
    let model = CompressionModel::new(LawKind::NeoHookean, capsule, CompressionOptions::default());
    let unit = model.unit_curve(&[], &x).unwrap();
    let offset = 2e-6;
    let y: Vec<f64> = unit.iter().map(|f| mu * f + offset).collect();
    let fit = fit_model(&model, &x, &y, None).unwrap();
    eprintln!("fit: {:?} = {:?}", fit.names, fit.values);
    assert!((fit.value("mu_N_per_m").unwrap() / mu - 1.0).abs() < 1e-6);
    assert!((fit.value("offset_N").unwrap() - offset).abs() < 1e-9);
}

/// A solve that runs out of Newton iterations reports the scaled residual of
/// its last iterate, not NaN.
#[test]
fn failed_solve_reports_a_finite_residual() {
    let law = mr();
    let opts = CompressionOptions { max_newton: 0, ..CompressionOptions::default() };
    let s = CompressionSolver::new(&law, RestCapsule::new(1.0, 1.2).unwrap(), opts).unwrap();
    let err = s.solve(0.3).unwrap_err();
    let CompressionError::NoConvergence { residual, .. } = err else { panic!("{err}") };
    assert!(residual.is_finite() && residual > 0.0, "{residual}");
    assert!(!err.to_string().contains("NaN"), "{err}");
}
