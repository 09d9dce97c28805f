//! `keyhole shear`: the small-deformation steady state of a capsule in
//! simple shear flow (Barthès-Biesel).

use crate::args::ShearArgs;
use crate::commands::shared::check_writable;
use anyhow::{bail, Result};
use keyhole::bounds;
use keyhole::io::plot;

pub fn run(a: ShearArgs) -> Result<()> {
    use keyhole::mechanics::shear::ShearCapsule;
    check_writable(&a.plot, a.force)?;
    if !(a.epsilon >= 0.0 && a.epsilon < 0.1) {
        bail!("--epsilon {} is outside the small-deformation theory's range [0, 0.1)", a.epsilon);
    }
    bounds::in_range("--lambda", a.lambda, keyhole::mechanics::shear::VISCOSITY_RATIO_RANGE)?;
    bounds::in_range("--psi", a.psi, keyhole::mechanics::shear::PSI_PRIME_RANGE)?;
    bounds::count_in_range("--points", a.points, (4, bounds::MAX_CURVE_POINTS))?;
    let c = ShearCapsule::checked(a.epsilon, a.lambda, a.psi)?;
    let r = c.result();
    say!("capsule in simple shear: ε = {}, λ = {}, Ψ′ = {}", a.epsilon, a.lambda, a.psi);
    say!("Taylor deformation D = {:.6} (first order 25ε/4 = {:.6})", r.deformation, r.deformation_first_order);
    say!(
        "orientation {:.4}° (analytic), {:.4}° (profile)",
        r.orientation.to_degrees(),
        r.orientation_numeric.to_degrees()
    );
    say!("vorticity semi-axis {:.6}, tank-treading rate {} G", r.vorticity_axis, r.tank_treading_rate);
    let profile = c.profile(a.points);
    say!("{:>10} {:>10} {:>10} {:>10}", "theta_deg", "x1", "x2", "r");
    for p in &profile {
        say!("{:>10.2} {:>10.6} {:>10.6} {:>10.6}", p.theta.to_degrees(), p.x1, p.x2, p.r);
    }
    if let Some(path) = &a.plot {
        let fine = c.profile(361);
        let pts: Vec<(f64, f64)> = fine.iter().map(|p| (p.x1, p.x2)).collect();
        let title = format!(
            "capsule in shear, ε = {}, λ = {}: D = {:.4}, θ = {:.2}°",
            a.epsilon,
            a.lambda,
            r.deformation,
            r.orientation.to_degrees()
        );
        plot::shape_figure(path, a.force, &title, &pts)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
