//! The bulk-indentation model against the engine: a rigid sphere pressed
//! into a neo-Hookean, nearly incompressible specimen on the axisymmetric
//! ring mesh of `keyhole::rigs::bulk`, at several mesh resolutions, beside
//! the small-strain model (Hertz × the Dimitriadis et al. 2002 thickness
//! correction) and the large-deformation model of
//! `keyhole::mechanics::bulk::large`.
//!
//! Run: `cargo run --release --no-default-features --example bulk_engine --
//! [h/R] [bonded|sliding] [elements per R, …]`, e.g. `-- 5 bonded 16 32 64`
//! (the defaults). `table [N]` prints the large-deformation table instead
//! (h = 20 R, bonded, N = 64 elements per R by default), in the form
//! `mechanics/bulk/large.rs` holds it.

use keyhole::mechanics::bulk::{self, Base, BulkGeometry, Indenter};
use keyhole::rigs::bulk::{BulkIndentation, BulkRigOptions};
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

const MU: f64 = 1.0e-3;
const DEPTHS: [f64; 7] = [0.02, 0.05, 0.1, 0.2, 0.3, 0.45, 0.6];

fn run(
    h: f64,
    base: Base,
    per_radius: usize,
    depths: &[f64],
) -> Res<(Vec<keyhole::rigs::bulk::BulkPoint>, usize, f64)> {
    let t = Instant::now();
    let mut rig = BulkIndentation::new(BulkRigOptions::sphere(1.0, h, base, MU, per_radius)?)?;
    let dofs = rig.n_dofs();
    let points = rig.indent(depths, 0.025)?;
    Ok((points, dofs, t.elapsed().as_secs_f64()))
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("table") {
        let n = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(64);
        return table(n);
    }
    let h: f64 = args.first().map(|s| s.parse()).transpose()?.unwrap_or(5.0);
    let base = match args.get(1).map(String::as_str) {
        None | Some("bonded") => Base::Bonded,
        Some("sliding") => Base::Sliding,
        Some(other) => return Err(format!("base must be bonded or sliding, got {other}").into()),
    };
    let levels: Vec<usize> =
        if args.len() > 2 { args[2..].iter().map(|s| s.parse()).collect::<Result<_, _>>()? } else { vec![16, 32, 64] };
    let g = BulkGeometry { indenter: Indenter::Sphere, radius_mm: 1.0, thickness_mm: Some(h), base };
    let e = 3.0 * MU;
    println!("sphere R = 1 mm into h = {h} mm ({base:?}), neo-Hookean μ = {MU} N/mm², κ = 1000 μ");
    let mut all = vec![];
    for &n in &levels {
        let (points, dofs, secs) = run(h, base, n, &DEPTHS)?;
        println!("\n{n} elements per R: {dofs} unknowns, {secs:.1} s");
        println!("  d/R    F engine (N)   small-strain   ratio    large-def.   ratio   base/F   a/√(Rd)  Newton");
        for p in &points {
            let small = bulk::force_small_strain(&g, e, p.depth_mm);
            let large = bulk::force(&g, e, p.depth_mm);
            println!(
                "  {:.2}  {:.6e}  {:.6e}  {:.4}   {:.6e}  {:.4}  {:.4}   {:.3}    {}",
                p.depth_mm,
                p.force_n,
                small,
                p.force_n / small,
                large,
                p.force_n / large,
                -p.base_reaction_n / p.force_n,
                p.contact_radius_mm / p.depth_mm.sqrt(),
                p.newton_iterations
            );
        }
        all.push((n, points));
    }
    if all.len() >= 2 {
        let (n1, a) = &all[all.len() - 2];
        let (n2, b) = &all[all.len() - 1];
        println!("\nRichardson from {n1} and {n2} per R (order 2 assumed; the observed order beside it):");
        for (k, (p, q)) in a.iter().zip(b).enumerate() {
            let extrapolated = q.force_n + (q.force_n - p.force_n) / 3.0;
            let order = if all.len() >= 3 {
                let o = &all[all.len() - 3].1[k];
                ((p.force_n - o.force_n) / (q.force_n - p.force_n)).abs().log2()
            } else {
                f64::NAN
            };
            let small = bulk::force_small_strain(&g, e, p.depth_mm);
            let large = bulk::force(&g, e, p.depth_mm);
            println!(
                "  d/R {:.2}: {:.6e} N, finest mesh {:+.2} % from it, small-strain {:+.2} %, large-def. {:+.2} %, order {:.2}",
                p.depth_mm,
                extrapolated,
                100.0 * (q.force_n / extrapolated - 1.0),
                100.0 * (small / extrapolated - 1.0),
                100.0 * (large / extrapolated - 1.0),
                order
            );
        }
    }
    Ok(())
}

/// The large-deformation table: F_engine / F_small-strain on a thick bonded
/// specimen (h = 20 R) at `per_radius` elements per R.
fn table(per_radius: usize) -> Res<()> {
    let h = 20.0;
    let mut depths = vec![0.01, 0.02, 0.03, 0.05, 0.075];
    depths.extend((2..=20).map(|k| 0.05 * f64::from(k)));
    let (points, dofs, secs) = run(h, Base::Bonded, per_radius, &depths)?;
    let g = BulkGeometry { indenter: Indenter::Sphere, radius_mm: 1.0, thickness_mm: Some(h), base: Base::Bonded };
    eprintln!("{per_radius} per R: {dofs} unknowns, {secs:.0} s");
    for p in &points {
        let small = bulk::force_small_strain(&g, 3.0 * MU, p.depth_mm);
        println!("    ({:.3}, {:.4}),", p.depth_mm, p.force_n / small);
    }
    Ok(())
}
