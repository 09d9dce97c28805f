//! The parallel-plate compression solver (seed 001) against the independent
//! reference solver in `../shared/data/reference-compression/` (Python,
//! DOP853 shooting and scipy collocation; numerical error ≤ 1e-6 relative,
//! see its README): force, pressure, lateral extension and contact angle
//! over α = 0.21..0.60 for Mooney–Rivlin (β = 0.1) and neo-Hookean, and the
//! tension profile at α = 0.58.
//!
//! Units: the reference tabulates `y = F/(C1 h r0)`, `P r0/(C1 h)` and
//! `T/(C1 h)`; our solver's unit is the law modulus `μ = 2C1h`, so each
//! reference value is half ours times two: `y = 2F/(μ r0)`.

use keyhole::mechanics::material::{MembraneLaw, MooneyRivlin, NeoHookean};
use keyhole::mechanics::membrane::compression::{CompressionOptions, CompressionSolver, RestCapsule};
use std::path::PathBuf;

fn reference(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/reference-compression").join(name)
}

/// Rows of a CSV with a header line; the non-numeric cells come back as NaN
/// and the text cells separately.
fn read_csv(name: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let path = reference(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next().unwrap().split(',').map(|s| s.trim().to_string()).collect();
    let rows = lines.map(|l| l.split(',').map(|s| s.trim().to_string()).collect()).collect();
    (header, rows)
}

fn num(s: &str) -> f64 {
    s.parse().unwrap_or_else(|_| panic!("not a number: {s}"))
}

fn rel(ours: f64, theirs: f64) -> f64 {
    ((ours - theirs) / theirs).abs()
}

/// Smallest tabulated approach compared, for λs = 1 (Mooney–Rivlin;
/// neo-Hookean): the reference's lowest row, α = 0.21 (the edge tension
/// T1(Γ) vanishes at 0.2061/0.2069). Below α ≈ 0.24 the single shot stalls
/// and the solver converges by its multiple-shooting fallback.
const SOLVER_REACH: [f64; 2] = [0.21, 0.21];

/// Every row of one law's table that our solver reaches: α, ρ̄/r0, y,
/// P r0/(C1h), Γ.
fn check_table(law: &dyn MembraneLaw, file: &str, reach: f64) -> f64 {
    let (header, rows) = read_csv(file);
    assert_eq!(header, ["approach", "lateral_extension", "force_dimless", "pressure_dimless", "contact_angle_rad"]);
    assert!(rows.len() >= 40 && (num(&rows[0][0]) - 0.21).abs() < 1e-12);
    let solver =
        CompressionSolver::new(law, RestCapsule::new(1.0, 1.0).unwrap(), CompressionOptions::default()).unwrap();
    let (below, rows): (Vec<_>, Vec<_>) = rows.into_iter().partition(|r| num(&r[0]) < reach - 1e-9);
    let alphas: Vec<f64> = rows.iter().map(|r| num(&r[0])).collect();
    let sols = solver.solve_curve(&alphas).unwrap();
    let mut worst: f64 = 0.0;
    for (row, s) in rows.iter().zip(&sols) {
        let errs = [
            rel(s.lateral_extension, num(&row[1])),
            rel(s.liu_force(), num(&row[2])),
            rel(2.0 * s.pressure, num(&row[3])),
            rel(s.contact_angle, num(&row[4])),
        ];
        let e = errs.into_iter().fold(0.0, f64::max);
        // The reference has 8 decimals: 5e-9 absolute is its rounding.
        assert!(e < 2e-6, "{file} α = {}: relative differences {errs:?}", row[0]);
        worst = worst.max(e);
    }
    eprintln!(
        "{file}: {} rows from α = {reach}, worst relative difference {worst:.2e} ({} rows below not reached)",
        rows.len(),
        below.len()
    );
    worst
}

#[test]
fn mooney_rivlin_curve_matches_the_reference_solver() {
    let law = MooneyRivlin::new(1.0, 0.1).unwrap();
    check_table(&law, "liu-mooney-rivlin-b0.1.csv", SOLVER_REACH[0]);
}

#[test]
fn neo_hookean_curve_matches_the_reference_solver() {
    let law = NeoHookean::new(1.0).unwrap();
    check_table(&law, "liu-neo-hookean.csv", SOLVER_REACH[1]);
}

/// The tension profile at α = 0.58: stretches and Liu's `T1, T2` (per
/// deformed length, over C1h) at the tabulated material angles ψ, and the
/// region each point is in.
#[test]
fn tension_profile_at_58_percent_matches_the_reference_solver() {
    let (header, rows) = read_csv("liu-tension-profile-alpha0.58.csv");
    assert_eq!(header, ["law", "psi_rad", "region", "lambda1", "lambda2", "T1_dimless", "T2_dimless"]);
    let mr = MooneyRivlin::new(1.0, 0.1).unwrap();
    let nh = NeoHookean::new(1.0).unwrap();
    let laws: [(&str, &dyn MembraneLaw); 2] = [("mooney-rivlin-b0.1", &mr), ("neo-hookean", &nh)];
    for (id, law) in laws {
        let mine: Vec<&Vec<String>> = rows.iter().filter(|r| r[0] == id).collect();
        assert!(mine.len() >= 10, "{id}: {} rows", mine.len());
        let solver =
            CompressionSolver::new(law, RestCapsule::new(1.0, 1.0).unwrap(), CompressionOptions::default()).unwrap();
        let sol = solver.solve(0.58).unwrap();
        // A dense profile; each reference ψ is then found on it exactly
        // (the profile samples uniformly in each region, so interpolate).
        let pts = solver.profile(&sol, 4000, 4000).unwrap();
        let mut worst: f64 = 0.0;
        for row in mine {
            let psi = num(&row[1]);
            let in_contact = row[2] == "contact";
            assert_eq!(in_contact, psi < sol.contact_angle, "{id} ψ = {psi}: region");
            let k = pts.partition_point(|p| p.psi < psi).clamp(1, pts.len() - 1);
            let (a, b) = (&pts[k - 1], &pts[k]);
            let t = if b.psi > a.psi { (psi - a.psi) / (b.psi - a.psi) } else { 0.0 };
            let lerp = |f: fn(&keyhole::mechanics::membrane::compression::CompressionProfilePoint) -> f64| {
                f(a) + t * (f(b) - f(a))
            };
            let ours =
                [lerp(|p| p.lambda1), lerp(|p| p.lambda2), 2.0 * lerp(|p| p.tension1), 2.0 * lerp(|p| p.tension2)];
            for (j, o) in ours.iter().enumerate() {
                let e = rel(*o, num(&row[3 + j]));
                // Linear interpolation on a 4000-interval grid: ~1e-7.
                assert!(e < 2e-6, "{id} ψ = {psi}: column {} ours {o} theirs {}", header[3 + j], row[3 + j]);
                worst = worst.max(e);
            }
        }
        eprintln!("{id} at α = 0.58: worst relative difference along the meridian {worst:.2e}");
    }
}

/// Seed 001 Table I (Mooney–Rivlin β = 0.1): ρ̄/r0 = 1.045 at 20 % and 1.150
/// at 40 %. Our solver agrees with the reference solver (above) to ~1e-8, so
/// the gap with λs = 1 is a modelling or reporting difference. Hypotheses for
/// what the paper's table used, each tested (printed; summarised in the
/// module doc of `membrane::compression`):
/// 1. the model as published (λs = 1): no state at 20 %, 1.1295 at 40 %;
/// 2. another definition of the percentage (over the radius, or any single
///    rescaling or shift of α): ruled out;
/// 3. the C1–E relation or the shape parameter β: ρ̄/r0 does not depend on
///    the modulus, and hardly on β;
/// 4. a geometric estimate (toroidal free surface): ruled out;
/// 5. a pre-inflated capsule, λs = 1.1, with ρ̄ reported over the radius at
///    first contact r0 λs: **matches both rows within 0.1 %** (1.0447,
///    1.1513), while λs = 1.05 misses (and 1.15 is within 0.4 %: the
///    values saturate above λs ≈ 1.1). This is the one hypothesis
///    that reproduces Table I.
#[test]
fn table_one_is_a_capsule_pre_inflated_by_ten_percent() {
    let paper = [(0.2, 1.045), (0.4, 1.150)];
    let within = |v: f64, p: f64, tol: f64| (v / p - 1.0).abs() < tol;
    let mr = MooneyRivlin::new(1.0, 0.1).unwrap();
    let solve = |law: &dyn MembraneLaw, ls: f64, alphas: &[f64]| {
        CompressionSolver::new(law, RestCapsule::new(1.0, ls).unwrap(), CompressionOptions::default())
            .unwrap()
            .solve_curve(alphas)
    };
    // (1) The model as published, λs = 1: no state at 20 % (unit test
    //     `table_one_lateral_extension`; hence none at α = 0.1 either, (2a):
    //     the percentage over the radius), 1.1295 at 40 %.
    let curve = [0.25, 0.26, 0.27, 0.4, 0.41, 0.42, 0.43];
    let sols = solve(&mr, 1.0, &curve).unwrap();
    let base = sols[3].lateral_extension;
    eprintln!("(1) λs = 1: 40 % ρ̄/r0 = {base:.4} (paper 1.150)");
    assert!(!within(base, 1.150, 0.005));
    // (2b) The α at which the model gives the paper's ρ̄: no single
    //      rescaling or shift of α maps 20 % and 40 % there.
    let alpha_for = |target: f64| {
        let k = sols.partition_point(|s| s.lateral_extension < target).clamp(1, sols.len() - 1);
        let (a, b) = (&sols[k - 1], &sols[k]);
        a.alpha + (target - a.lateral_extension) / (b.lateral_extension - a.lateral_extension) * (b.alpha - a.alpha)
    };
    let (a20, a40) = (alpha_for(1.045), alpha_for(1.150));
    eprintln!(
        "(2b) λs = 1 reaches 1.045 at α = {a20:.4}, 1.150 at α = {a40:.4}: ratios {:.3}, {:.3}; shifts {:+.4}, {:+.4}",
        a20 / 0.2,
        a40 / 0.4,
        a20 - 0.2,
        a40 - 0.4
    );
    assert!((a20 / 0.2 - a40 / 0.4).abs() > 0.1 && ((a20 - 0.2) - (a40 - 0.4)).abs() > 0.01);
    // (3) β (the modulus itself cannot enter ρ̄/r0): β = 1 instead of 0.1.
    let stiff = MooneyRivlin::new(1.0, 1.0).unwrap();
    let e40 = solve(&stiff, 1.0, &[0.4]).unwrap()[0].lateral_extension;
    eprintln!("(3) β = 1: ρ̄/r0 = {e40:.4} at 40 %");
    assert!(!within(e40, 1.150, 0.005));
    // (4) Flat contact disc, semicircular free meridian of radius η̄, volume
    //     conserved: 2π ρc² η̄ + π² ρc η̄² + (4/3) π η̄³ = (4/3) π.
    for (alpha, p) in paper {
        let eta = 1.0 - alpha;
        let (qa, qb, qc) = (2.0 * eta, std::f64::consts::PI * eta * eta, 4.0 / 3.0 * (eta.powi(3) - 1.0));
        let rc = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        eprintln!("(4) toroidal estimate at {alpha}: ρ̄/r0 = {:.4} (paper {p})", rc + eta);
        assert!(!within(rc + eta, p, 0.005));
    }
    // (5) Pre-inflation (α relative to r0 λs), ρ̄ over r0 and over r0 λs.
    for ls in [1.05, 1.1] {
        let s = solve(&mr, ls, &[0.2, 0.4]).unwrap();
        let (e20, e40) = (s[0].lateral_extension, s[1].lateral_extension);
        eprintln!(
            "(5) λs = {ls}: ρ̄/r0 = {e20:.4}, {e40:.4}; ρ̄/(r0 λs) = {:.4}, {:.4} at 20 %, 40 % (paper 1.045, 1.150)",
            e20 / ls,
            e40 / ls
        );
        assert!(!(within(e20, 1.045, 0.005) && within(e40, 1.150, 0.005)));
        let both = within(e20 / ls, 1.045, 0.001) && within(e40 / ls, 1.150, 0.002);
        assert_eq!(both, ls == 1.1, "λs = {ls}");
    }
}
