//! The generator's own solver for a slack membrane under the probe:
//! axisymmetric finite elements that minimise the relaxed (tension-field)
//! energy, instead of the analysis's shooting. It shares only the
//! constitutive law with [`crate::mechanics::membrane::slack`] (the
//! physics being modelled), not the method: the analysis integrates the
//! equilibrium ODEs of seed 000 (eqs. (4.9)–(4.10)) with DOP853 and shoots
//! on two unknowns; this discretises the meridian into `N` straight
//! conical frusta and finds the nodes' positions by Newton's method on the
//! total energy, with the probe force from virtual work. Its tests are
//! also the slack solver's independent check, in the regime where part of
//! the annulus is taut and the cone is no longer exact.
//!
//! **The discrete energy.** Nodes at reference radii `R_i = a (A/a)^{i/N}`
//! (graded toward the probe, where the stretch is largest) move to
//! `(r_i, z_i)`, with `(r_0, z_0) = (a, d)` on the stuck probe edge and
//! `(r_N, z_N) = (A, 0)` in the clamp. Frustum `i` has meridional stretch
//! `λ1 = |x_{i+1} − x_i| / (R_{i+1} − R_i)` and hoop stretch
//! `λ2 = (r_i + r_{i+1}) / (R_i + R_{i+1})`, and energy
//! `2π R̄ ΔR w̃(λ1, λ2)` with `R̄` the mid radius; the total is minimised over
//! the inner nodes. The probe force is `∂E/∂z_0` at the minimum. The
//! error is second order in the element size; a Richardson step from `N`
//! and `2N` elements takes it to well below the noise of any recording.
//!
//! **Why hand-written**: the Hessian is block-tridiagonal (2×2 blocks, one
//! per inner node), solved by the block Thomas algorithm in `O(N)`; a
//! general sparse solver would add nothing but set-up cost to a system of
//! this shape, solved thousands of times per case.

use crate::mechanics::material::{MaterialError, MembraneLaw};
use crate::mechanics::membrane::slack::onset_for_lambda0;
use crate::mechanics::membrane::{Geometry, Slack};
use std::f64::consts::PI;

/// A 2×2 block.
type B2 = [[f64; 2]; 2];

/// Why the discrete solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FeError {
    #[error("the membrane law failed in the finite-element solve at depth {depth} mm: {source}")]
    Material { depth: f64, source: MaterialError },
    #[error("the finite-element energy minimisation did not converge at depth {depth} mm")]
    NoConvergence { depth: f64 },
}

/// The discretised slack membrane on a rig.
pub struct SlackFe<'a, L: MembraneLaw + ?Sized> {
    law: Slack<'a, L>,
    geometry: Geometry,
    radii: Vec<f64>,
}

/// The assembled system at one set of positions: total energy, gradient
/// per node, the Hessian's diagonal and upper blocks per node, and the
/// probe force `∂E/∂z_0`.
struct Assembled {
    energy: f64,
    grad: Vec<[f64; 2]>,
    diag: Vec<B2>,
    upper: Vec<B2>,
    probe: f64,
}

/// One element's energy, gradient (local dofs `r_i, z_i, r_{i+1}, z_{i+1}`)
/// and Hessian.
struct Element {
    energy: f64,
    grad: [f64; 4],
    hess: [[f64; 4]; 4],
}

impl<'a, L: MembraneLaw + ?Sized> SlackFe<'a, L> {
    /// `elements` frusta between the probe edge and the clamp.
    pub fn new(law: &'a L, lambda0: f64, geometry: Geometry, elements: usize) -> Result<Self, MaterialError> {
        let (a, big_a) = (geometry.probe_radius, geometry.clamp_radius);
        let n = elements.max(4);
        let radii = (0..=n).map(|i| if i == n { big_a } else { a * (big_a / a).powf(i as f64 / n as f64) }).collect();
        Ok(Self { law: Slack::new(law, lambda0)?, geometry, radii })
    }

    fn element(&self, i: usize, x: &[[f64; 2]]) -> Result<Element, MaterialError> {
        let (r0, r1) = (self.radii[i], self.radii[i + 1]);
        let dr_ref = r1 - r0;
        let weight = 2.0 * PI * 0.5 * (r0 + r1) * dr_ref;
        let (p, q) = (x[i], x[i + 1]);
        let d = [q[0] - p[0], q[1] - p[1]];
        let len = d[0].hypot(d[1]);
        let l1 = len / dr_ref;
        let l2 = (p[0] + q[0]) / (r0 + r1);
        let t = self.law.tensions(l1, l2)?;
        let w = self.law.energy(l1, l2)?;
        let n = [d[0] / len, d[1] / len];
        // ∇λ1 and ∇λ2 over (r_i, z_i, r_{i+1}, z_{i+1}).
        let g1 = [-n[0] / dr_ref, -n[1] / dr_ref, n[0] / dr_ref, n[1] / dr_ref];
        let h = 1.0 / (r0 + r1);
        let g2 = [h, 0.0, h, 0.0];
        let mut grad = [0.0; 4];
        let mut hess = [[0.0; 4]; 4];
        // ∂²λ1/∂Δ² = (I − n nᵀ)/(ℓ ΔR), with Δ = x_{i+1} − x_i.
        let p11 = [[1.0 - n[0] * n[0], -n[0] * n[1]], [-n[0] * n[1], 1.0 - n[1] * n[1]]];
        let c = 1.0 / (len * dr_ref);
        for a in 0..4 {
            grad[a] = weight * (t.t1 * g1[a] + t.t2 * g2[a]);
            for b in 0..4 {
                let sign = if (a < 2) == (b < 2) { 1.0 } else { -1.0 };
                let geometric = t.t1 * sign * c * p11[a % 2][b % 2];
                let material =
                    t.dt1_dl1 * g1[a] * g1[b] + t.dt1_dl2 * (g1[a] * g2[b] + g2[a] * g1[b]) + t.dt2_dl2 * g2[a] * g2[b];
                hess[a][b] = weight * (geometric + material);
            }
        }
        Ok(Element { energy: weight * w, grad, hess })
    }

    /// Total energy, gradient and block-tridiagonal Hessian over the inner
    /// nodes, and the probe force `∂E/∂z_0`.
    fn assemble(&self, x: &[[f64; 2]]) -> Result<Assembled, MaterialError> {
        let n = self.radii.len() - 1;
        let (mut energy, mut probe) = (0.0, 0.0);
        let mut grad = vec![[0.0; 2]; n + 1];
        let mut diag = vec![[[0.0; 2]; 2]; n + 1];
        let mut off = vec![[[0.0; 2]; 2]; n + 1];
        for i in 0..n {
            let e = self.element(i, x)?;
            energy += e.energy;
            if i == 0 {
                probe += e.grad[1];
            }
            for a in 0..2 {
                grad[i][a] += e.grad[a];
                grad[i + 1][a] += e.grad[2 + a];
                for b in 0..2 {
                    diag[i][a][b] += e.hess[a][b];
                    diag[i + 1][a][b] += e.hess[2 + a][2 + b];
                    off[i][a][b] += e.hess[a][2 + b];
                }
            }
        }
        Ok(Assembled { energy, grad, diag, upper: off, probe })
    }

    /// The equilibrium at probe depth `depth` from the node positions `x`
    /// (a previous depth's, or the straight cone when `None`), and the
    /// probe force. `x` is updated in place.
    pub fn solve(&self, depth: f64, x: &mut Vec<[f64; 2]>) -> Result<f64, FeError> {
        let material = |source| FeError::Material { depth, source };
        let (a, big_a) = (self.geometry.probe_radius, self.geometry.clamp_radius);
        let n = self.radii.len() - 1;
        if x.len() != n + 1 {
            *x = self.radii.iter().map(|&r| [r, depth * (big_a - r) / (big_a - a)]).collect();
        } else {
            // Continuation: keep the radii, scale the heights to the new depth.
            let z0 = x[0][1];
            for p in x.iter_mut() {
                p[1] = if z0 > 0.0 { p[1] * depth / z0 } else { 0.0 };
            }
        }
        x[0] = [a, depth];
        x[n] = [big_a, 0.0];
        let scale = big_a;
        for _ in 0..200 {
            let Assembled { energy, grad, diag, upper: off, .. } = self.assemble(x).map_err(material)?;
            let Some(step) = block_thomas(&diag[1..n], &off[1..n - 1], &grad[1..n]) else {
                return Err(FeError::NoConvergence { depth });
            };
            let size = step.iter().fold(0.0f64, |m, s| m.max(s[0].abs()).max(s[1].abs()));
            if size <= 1e-12 * scale {
                // Converged: the last Newton step is below rounding of the positions' use.
                for i in 1..n {
                    x[i] = [x[i][0] - step[i - 1][0], x[i][1] - step[i - 1][1]];
                }
                return Ok(self.assemble(x).map_err(material)?.probe.abs());
            }
            // Backtracking on the energy along the Newton direction.
            let slope: f64 = step.iter().zip(&grad[1..n]).map(|(s, g)| -(s[0] * g[0] + s[1] * g[1])).sum();
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..40 {
                let trial: Vec<[f64; 2]> = std::iter::once(x[0])
                    .chain((1..n).map(|i| [x[i][0] - alpha * step[i - 1][0], x[i][1] - alpha * step[i - 1][1]]))
                    .chain(std::iter::once(x[n]))
                    .collect();
                if let Ok(Assembled { energy: e_trial, .. }) = self.assemble(&trial) {
                    if e_trial <= energy + 1e-4 * alpha * slope.min(0.0) + 1e-15 * energy.abs() {
                        *x = trial;
                        accepted = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !accepted {
                return Err(FeError::NoConvergence { depth });
            }
            if alpha * size <= 1e-13 * scale {
                return Ok(self.assemble(x).map_err(material)?.probe.abs());
            }
        }
        Err(FeError::NoConvergence { depth })
    }

    /// The force at each depth (ascending order is fastest), zero where the
    /// straight meridian is not longer than the free one.
    pub fn forces(&self, depths: &[f64]) -> Result<Vec<f64>, FeError> {
        let onset = onset_for_lambda0(self.law.lambda0(), self.geometry);
        let mut order: Vec<usize> = (0..depths.len()).collect();
        order.sort_by(|&i, &j| depths[i].total_cmp(&depths[j]));
        let mut out = vec![0.0; depths.len()];
        let mut x: Vec<[f64; 2]> = vec![];
        for i in order {
            // Just beyond the onset the strings are barely taut: start there from the cone.
            if depths[i] > onset * (1.0 + 1e-9) {
                out[i] = self.solve(depths[i], &mut x)?;
            }
        }
        Ok(out)
    }
}

/// Richardson extrapolation of the forces on `n` and `2n` elements (second
/// order): `F ≈ (4 F_2n − F_n)/3`.
pub fn slack_forces<L: MembraneLaw + ?Sized>(
    law: &L,
    lambda0: f64,
    geometry: Geometry,
    elements: usize,
    depths: &[f64],
) -> Result<Vec<f64>, FeError> {
    let coarse = SlackFe::new(law, lambda0, geometry, elements)
        .map_err(|source| FeError::Material { depth: 0.0, source })?
        .forces(depths)?;
    let fine = SlackFe::new(law, lambda0, geometry, 2 * elements)
        .map_err(|source| FeError::Material { depth: 0.0, source })?
        .forces(depths)?;
    Ok(coarse.iter().zip(&fine).map(|(c, f)| (4.0 * f - c) / 3.0).collect())
}

fn inv2(m: B2) -> Option<B2> {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let norm = m[0][0].abs().max(m[1][1].abs()).max(m[0][1].abs());
    if !(det.abs() > 1e-300 && det.abs() > 1e-30 * norm * norm) {
        return None;
    }
    Some([[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]])
}

fn mul2(a: B2, b: B2) -> B2 {
    [
        [a[0][0] * b[0][0] + a[0][1] * b[1][0], a[0][0] * b[0][1] + a[0][1] * b[1][1]],
        [a[1][0] * b[0][0] + a[1][1] * b[1][0], a[1][0] * b[0][1] + a[1][1] * b[1][1]],
    ]
}

fn mulv(a: B2, v: [f64; 2]) -> [f64; 2] {
    [a[0][0] * v[0] + a[0][1] * v[1], a[1][0] * v[0] + a[1][1] * v[1]]
}

fn transpose(a: B2) -> B2 {
    [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
}

/// Solves the symmetric block-tridiagonal system with diagonal blocks
/// `diag[k]`, upper blocks `upper[k]` (between unknowns `k` and `k+1`) and
/// right side `rhs`, by block Gaussian elimination without pivoting
/// (the Hessian is positive definite near a minimum). `None` on a singular
/// pivot block.
fn block_thomas(diag: &[B2], upper: &[B2], rhs: &[[f64; 2]]) -> Option<Vec<[f64; 2]>> {
    let m = diag.len();
    let mut d = diag.to_vec();
    let mut b = rhs.to_vec();
    for k in 1..m {
        let l = mul2(transpose(upper[k - 1]), inv2(d[k - 1])?);
        let lu = mul2(l, upper[k - 1]);
        let lb = mulv(l, b[k - 1]);
        for i in 0..2 {
            b[k][i] -= lb[i];
            for j in 0..2 {
                d[k][i][j] -= lu[i][j];
            }
        }
    }
    let mut x = vec![[0.0; 2]; m];
    x[m - 1] = mulv(inv2(d[m - 1])?, b[m - 1]);
    for k in (0..m - 1).rev() {
        let ux = mulv(upper[k], x[k + 1]);
        x[k] = mulv(inv2(d[k])?, [b[k][0] - ux[0], b[k][1] - ux[1]]);
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::material::FungDemiray;
    use crate::mechanics::membrane::{SlackIndentation, SolverOptions};

    /// The block Thomas solve against a dense solve of the same system.
    #[test]
    fn block_thomas_solves_a_block_tridiagonal_system() {
        let m = 5;
        let diag: Vec<B2> = (0..m).map(|k| [[4.0 + k as f64, 0.5], [0.5, 3.0]]).collect();
        let upper: Vec<B2> = (0..m - 1).map(|k| [[-1.0, 0.2 * k as f64], [0.1, -0.7]]).collect();
        let rhs: Vec<[f64; 2]> = (0..m).map(|k| [k as f64, 1.0 - k as f64]).collect();
        let x = block_thomas(&diag, &upper, &rhs).unwrap();
        // Residual of A x = b with A assembled from the blocks.
        for k in 0..m {
            let mut r = mulv(diag[k], x[k]);
            if k + 1 < m {
                let u = mulv(upper[k], x[k + 1]);
                r = [r[0] + u[0], r[1] + u[1]];
            }
            if k > 0 {
                let l = mulv(transpose(upper[k - 1]), x[k - 1]);
                r = [r[0] + l[0], r[1] + l[1]];
            }
            assert!((r[0] - rhs[k][0]).abs() < 1e-12 && (r[1] - rhs[k][1]).abs() < 1e-12, "{k}: {r:?}");
        }
    }

    /// The element's gradient and Hessian against central differences of
    /// its energy, in a taut and a wrinkled element.
    #[test]
    fn element_derivatives_match_finite_differences() {
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        let fe = SlackFe::new(&law, 0.97, Geometry::SEED_RIG, 8).unwrap();
        let (r0, r1) = (fe.radii[2], fe.radii[3]);
        for x in [
            vec![[0.0; 2], [0.0; 2], [r0 * 1.01, 6.0], [r1 * 1.0, 4.4], [0.0; 2]],
            vec![[0.0; 2], [0.0; 2], [r0 * 0.9, 6.0], [r1 * 0.9, 5.0], [0.0; 2]],
        ] {
            let e = fe.element(2, &x).unwrap();
            let h = 1e-6;
            for a in 0..4 {
                let (node, k) = (2 + a / 2, a % 2);
                let mut xp = x.clone();
                xp[node][k] += h;
                let mut xm = x.clone();
                xm[node][k] -= h;
                let (ep, em) = (fe.element(2, &xp).unwrap(), fe.element(2, &xm).unwrap());
                let g = (ep.energy - em.energy) / (2.0 * h);
                assert!((g - e.grad[a]).abs() < 1e-6 * (1.0 + g.abs()), "grad {a}: {} vs {g}", e.grad[a]);
                for b in 0..4 {
                    let hb = (ep.grad[b] - em.grad[b]) / (2.0 * h);
                    assert!(
                        (hb - e.hess[a][b]).abs() < 1e-5 * (1.0 + hb.abs()),
                        "hess {a}{b}: {} vs {hb}",
                        e.hess[a][b]
                    );
                }
            }
        }
    }

    /// The discrete energy minimum converges at second order to the
    /// shooting solution of the slack membrane, where part of the annulus
    /// is taut (the cone is not the solution there) and where all of it is
    /// wrinkled; the Richardson step agrees to 1e-5.
    #[test]
    fn finite_elements_converge_to_the_shooting_solution() {
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        let g = Geometry::SEED_RIG;
        let shooting = SlackIndentation::with_onset(&law, 3.0, g, SolverOptions::with_rtol(1e-11)).unwrap();
        let lambda0 = shooting.lambda0();
        let depths = [3.3, 6.0, 10.0, 14.0];
        let reference: Vec<f64> = shooting.solve_curve(&depths).unwrap().iter().map(|s| s.force).collect();
        let f = |n| SlackFe::new(&law, lambda0, g, n).unwrap().forces(&depths).unwrap();
        let (f1, f2) = (f(100), f(200));
        let rich = slack_forces(&law, lambda0, g, 100, &depths).unwrap();
        for i in 0..depths.len() {
            let (e1, e2) = ((f1[i] - reference[i]).abs(), (f2[i] - reference[i]).abs());
            let er = (rich[i] - reference[i]).abs() / reference[i];
            println!(
                "d {}: shooting {:.8e}, FE 100 {:.2e}, 200 {:.2e} (ratio {:.2}), Richardson {:.1e}",
                depths[i],
                reference[i],
                e1 / reference[i],
                e2 / reference[i],
                e1 / e2,
                er
            );
            assert!(e1 / e2 > 3.0 && e1 / e2 < 5.0, "d {}: not second order ({e1} → {e2})", depths[i]);
            assert!(er < 1e-5, "d {}: Richardson {er}", depths[i]);
        }
        let cone = shooting.cone(10.0).unwrap().unwrap();
        assert!(!cone.wrinkled_everywhere, "the 10 mm case must have a taut region");
        assert!(SlackFe::new(&law, lambda0, g, 50).unwrap().forces(&[2.0, 2.9]).unwrap() == vec![0.0, 0.0]);
    }
}
