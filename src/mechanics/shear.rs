//! Small-deformation theory of a spherical capsule freely suspended in simple
//! shear flow (Barthès-Biesel 1980, seed 002).
//!
//! This module owns the closed-form results of the seed's regular
//! perturbation expansion in `ε = μGd/(Eh)` (§4): the first-order ellipsoid
//! and its 45° orientation (§5), the second-order shape with its dependence on
//! the viscosity ratio `λ` and on the elastic parameter `Ψ'` (§6, eqs.
//! (6.14)–(6.20)), the Taylor deformation `D = (L − B)/(L + B)`, the
//! orientation angle and the tank-treading membrane velocity (eq. (5.6)).
//!
//! Non-dimensional: lengths over the radius `d`, velocities over `Gd`,
//! tensions over `Eh`. Axes: `x1` along the flow, `x2` along the gradient,
//! `x3` along the vorticity (`v1 = G x2`); `φ` is the polar angle from `x3`
//! and `θ` the azimuth from `x1`, so the shear plane is `φ = π/2`.
//!
//! What is re-derived and what is read from the OCR text, and the
//! consequences (`D = 25ε/4 + O(ε³)`, the orientation, the range of
//! validity), are in `docs/models/shear.md` (§ What is re-derived and what
//! is read from the OCR text, § Consequences).

use crate::mechanics::material::{Law, MaterialError, MembraneLaw};
use std::f64::consts::{FRAC_PI_4, PI};

/// `J12`, the first-order radial displacement tensor (5.4).
pub const J12: f64 = 25.0 / 4.0;
/// `K12`, the first-order tangential displacement tensor (5.4).
pub const K12: f64 = 15.0 / 4.0;
/// Coefficient of the Eulerian correction in (6.19): `J12 K12 − K12²/4`.
pub const EULER_CORRECTION: f64 = J12 * K12 - K12 * K12 / 4.0;
/// `λ`- and `Ψ'`-free coefficient of `cos²φ` in `w3/(25/4)` (6.14), as printed.
pub const COS2_COEFF: f64 = 14.27;
/// `λ`- and `Ψ'`-free coefficient of `cos⁴φ` and `−sin⁴φ cos 4θ` in `w3/(25/4)`, as printed.
pub const COS4_COEFF: f64 = 2.67;

/// The capillary-like number `ε = μGd/(Eh)` (§4): viscosity `μ` (Pa·s),
/// shear rate `G` (1/s), radius `d` (m), `Eh` (N/m).
pub fn capillary_number(viscosity: f64, shear_rate: f64, radius: f64, young_thickness: f64) -> f64 {
    viscosity * shear_rate * radius / young_thickness
}

/// `E = 3(Φ + Ψ)` (§4) from the material functions at rest.
pub fn young_modulus(phi: f64, psi: f64) -> f64 {
    3.0 * (phi + psi)
}

/// `Ψ' = Ψ/(Φ + Ψ)`, the one extra elastic parameter of the second order.
pub fn psi_prime(phi: f64, psi: f64) -> f64 {
    psi / (phi + psi)
}

/// `(Eh in units of the law's modulus, Ψ')` for a law of the crate: `Eh =
/// (3/4) ∂t1/∂λ1` at rest; `Ψ' = β/(1 + β)` for Mooney–Rivlin (`Φ = 2C1`,
/// `Ψ = 2C2`), 0 for neo-Hookean and Fung–Demiray (functions of `I1` only).
pub fn law_constants(law: &Law) -> Result<(f64, f64), MaterialError> {
    let eh = 0.75 * law.tensions(1.0, 1.0)?.dt1_dl1 / law.modulus();
    let pp = match law {
        Law::MooneyRivlin(m) => m.beta() / (1.0 + m.beta()),
        Law::NeoHookean(_) | Law::FungDemiray(_) => 0.0,
    };
    Ok((eh, pp))
}

/// One point of the profile in the shear plane (`x3 = 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearProfilePoint {
    pub theta: f64,
    pub x1: f64,
    pub x2: f64,
    pub r: f64,
}

/// Summary of the steady state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearResult {
    pub epsilon: f64,
    pub viscosity_ratio: f64,
    pub psi_prime: f64,
    /// `25ε/4` (§5).
    pub deformation_first_order: f64,
    /// `(L − B)/(L + B)` of the second-order profile in the shear plane.
    pub deformation: f64,
    /// `π/4 − ε(209λ + 276)/80` (rad), the analytic second-order orientation.
    pub orientation: f64,
    /// Angle of the largest radius of the second-order profile (rad).
    pub orientation_numeric: f64,
    /// Semi-axis along the vorticity, `r(φ = 0)`.
    pub vorticity_axis: f64,
    /// Angular velocity of membrane material (units of `G`): `1/2`.
    pub tank_treading_rate: f64,
}

/// Viscosity ratios the small-deformation theory is used for: its
/// corrections grow as `ε(209λ + 276)`, so a huge λ leaves the theory.
pub const VISCOSITY_RATIO_RANGE: (f64, f64) = (0.0, 1e3);
/// `Ψ′` of the membrane laws in use is of order one (neo-Hookean −1/4,
/// Mooney–Rivlin and Skalak laws within ±2); far outside, the second-order
/// terms dominate the first.
pub const PSI_PRIME_RANGE: (f64, f64) = (-100.0, 100.0);

/// A capsule in simple shear: `ε`, viscosity ratio `λ` and `Ψ'`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearCapsule {
    pub epsilon: f64,
    pub viscosity_ratio: f64,
    pub psi_prime: f64,
}

impl ShearCapsule {
    pub fn new(epsilon: f64, viscosity_ratio: f64, psi_prime: f64) -> Self {
        Self { epsilon, viscosity_ratio, psi_prime }
    }

    /// [`ShearCapsule::new`] with its inputs checked: `ε` in the small-deformation
    /// range `[0, 0.1)`, `λ` in [`VISCOSITY_RATIO_RANGE`], `Ψ′` in
    /// [`PSI_PRIME_RANGE`] (the expansion in ε assumes both are of order one).
    pub fn checked(epsilon: f64, viscosity_ratio: f64, psi_prime: f64) -> Result<Self, crate::bounds::BoundsError> {
        if !(0.0..0.1).contains(&epsilon) {
            return Err(crate::bounds::BoundsError::new("capillary number ε", epsilon, "[0, 0.1)"));
        }
        crate::bounds::in_range("viscosity ratio λ", viscosity_ratio, VISCOSITY_RATIO_RANGE)?;
        crate::bounds::in_range("Ψ′", psi_prime, PSI_PRIME_RANGE)?;
        Ok(Self::new(epsilon, viscosity_ratio, psi_prime))
    }

    /// First-order radius from `r² = 1 + 25ε x1x2` (5.5), to `O(ε)`.
    pub fn radius_first_order(&self, phi: f64, theta: f64) -> f64 {
        1.0 + J12 * self.epsilon * phi.sin().powi(2) * (2.0 * theta).sin()
    }

    fn cos2(&self) -> f64 {
        COS2_COEFF + 2.0 * self.psi_prime
    }
    fn cos4(&self) -> f64 {
        COS4_COEFF + 0.75 * self.psi_prime
    }

    /// Constant of `w3/(25/4)` fixed by the `O(ε²)` volume condition:
    /// `⟨w3⟩ = (4/5)·1275/64 − (25/4)²·4/15` over the sphere.
    fn constant(&self) -> f64 {
        let mean = (0.8 * EULER_CORRECTION - J12 * J12 * 4.0 / 15.0) / J12;
        mean - self.cos2() / 3.0 - self.cos4() / 5.0
    }

    /// The `O(ε²)` radial displacement `w3` (6.20) at the material angles.
    pub fn w3(&self, phi: f64, theta: f64) -> f64 {
        let (s, c) = phi.sin_cos();
        let (s2, c2) = (s * s, c * c);
        let lam = self.viscosity_ratio;
        J12 * (self.constant()
            + c2 * self.cos2()
            + c2 * c2 * self.cos4()
            + (209.0 * lam + 276.0) / 40.0 * s2 * (2.0 * theta).cos()
            - self.cos4() * s2 * s2 * (4.0 * theta).cos())
    }

    /// Second-order polar equation of the surface (6.19)–(6.20), at the
    /// deformed angles.
    pub fn radius(&self, phi: f64, theta: f64) -> f64 {
        let e = self.epsilon;
        let (s, c) = phi.sin_cos();
        let euler = EULER_CORRECTION * (1.0 - c.powi(4) + s.powi(4) * (4.0 * theta).cos());
        1.0 + J12 * e * s * s * (2.0 * theta).sin() + e * e * (self.w3(phi, theta) - euler)
    }

    /// Analytic orientation of the longest axis: `π/4 − ε(209λ + 276)/80`
    /// (maximising (6.19) at `φ = π/2` to `O(ε)` in the angle).
    pub fn orientation(&self) -> f64 {
        FRAC_PI_4 - self.epsilon * (209.0 * self.viscosity_ratio + 276.0) / 80.0
    }

    /// The second-order profile in the shear plane at `n` angles over `[0, 2π)`.
    pub fn profile(&self, n: usize) -> Vec<ShearProfilePoint> {
        (0..n)
            .map(|k| {
                let theta = 2.0 * PI * k as f64 / n as f64;
                let r = self.radius(PI / 2.0, theta);
                ShearProfilePoint { theta, x1: r * theta.cos(), x2: r * theta.sin(), r }
            })
            .collect()
    }

    /// Maximises `f` over `[a, b]` by a fine scan and golden-section refinement.
    fn argmax(f: impl Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
        let n = 2000;
        let (mut best, mut fb) = (a, f64::MIN);
        for k in 0..=n {
            let t = a + (b - a) * k as f64 / n as f64;
            let v = f(t);
            if v > fb {
                (best, fb) = (t, v);
            }
        }
        let h = (b - a) / n as f64;
        let (mut lo, mut hi) = (best - h, best + h);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..100 {
            let m1 = hi - g * (hi - lo);
            let m2 = lo + g * (hi - lo);
            if f(m1) > f(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        let t = 0.5 * (lo + hi);
        (t, f(t))
    }

    /// `(L, B, θ of L)` of the second-order profile in the shear plane.
    pub fn axes(&self) -> (f64, f64, f64) {
        let r = |t: f64| self.radius(PI / 2.0, t);
        let (tl, l) = Self::argmax(r, 0.0, PI / 2.0);
        let (_, mb) = Self::argmax(|t| -r(t), PI / 2.0, PI);
        (l, -mb, tl)
    }

    /// Taylor deformation `(L − B)/(L + B)` of the second-order profile.
    pub fn deformation(&self) -> f64 {
        let (l, b, _) = self.axes();
        (l - b) / (l + b)
    }

    /// Deformed position `X = x + εu(x)` of the material point `x` on the unit
    /// sphere, with the first-order `u` of (5.3).
    pub fn deformed_position(&self, x: [f64; 3]) -> [f64; 3] {
        let q = 2.0 * (J12 - K12) * x[0] * x[1];
        let kx = [K12 * x[1], K12 * x[0], 0.0];
        [0, 1, 2].map(|i| x[i] + self.epsilon * (q * x[i] + kx[i]))
    }

    /// Membrane velocity (units of `Gd`) at a point `X` of the deformed
    /// surface, to `O(ε)` (5.6): `v = ΩX + ε[2((J − K)X·ΩX)X + KΩX − ΩKX]`,
    /// `Ω12 = −Ω21 = 1/2`. It is the material derivative of `X = x + εu(x)`
    /// while the reference point `x` turns rigidly with `Ω` (tank treading).
    pub fn membrane_velocity(&self, x: [f64; 3]) -> [f64; 3] {
        let om = |v: [f64; 3]| [0.5 * v[1], -0.5 * v[0], 0.0];
        let k = |v: [f64; 3]| [K12 * v[1], K12 * v[0], 0.0];
        let ox = om(x);
        // (J − K) X·ΩX with (J − K) = (J12 − K12)(e1e2 + e2e1).
        let jk = (J12 - K12) * (x[0] * ox[1] + x[1] * ox[0]);
        let kox = k(ox);
        let okx = om(k(x));
        [0, 1, 2].map(|i| ox[i] + self.epsilon * (2.0 * jk * x[i] + kox[i] - okx[i]))
    }

    /// Angular velocity of the membrane material about the vorticity axis, in
    /// units of `G`: the rigid rotation `1/2` of the `O(1)` solution, for every
    /// `λ` (the seed, §7: tank treading is a solid-body rotation superposed on a
    /// steady elastic deformation; its period is `4π/G`).
    pub fn tank_treading_rate(&self) -> f64 {
        0.5
    }

    pub fn result(&self) -> ShearResult {
        let (l, b, tl) = self.axes();
        ShearResult {
            epsilon: self.epsilon,
            viscosity_ratio: self.viscosity_ratio,
            psi_prime: self.psi_prime,
            deformation_first_order: J12 * self.epsilon,
            deformation: (l - b) / (l + b),
            orientation: self.orientation(),
            orientation_numeric: tl,
            vorticity_axis: self.radius(0.0, 0.0),
            tank_treading_rate: self.tank_treading_rate(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::material::{MooneyRivlin, NeoHookean};

    #[test]
    fn first_order_is_the_45_degree_ellipsoid() {
        for &e in &[1e-4, 1e-3, 1e-2] {
            let c = ShearCapsule::new(e, 1.0, 0.0);
            let r = |t: f64| c.radius_first_order(PI / 2.0, t);
            let (tl, l) = ShearCapsule::argmax(r, 0.0, PI / 2.0);
            let (_, mb) = ShearCapsule::argmax(|t| -r(t), PI / 2.0, PI);
            let d = (l + mb) / (l - mb);
            assert!((tl - FRAC_PI_4).abs() < 1e-6, "{tl}");
            assert!((d / (25.0 * e / 4.0) - 1.0).abs() < 1e-12, "{d}");
            // r² = 1 + 25ε x1x2 to O(ε).
            let t: f64 = 0.3;
            let exact = (1.0 + 25.0 * e * t.cos() * t.sin()).sqrt();
            assert!((r(t) - exact).abs() < 100.0 * e * e);
        }
        assert!((EULER_CORRECTION - 19.921875).abs() < 1e-15);
    }

    #[test]
    fn orientation_depends_on_viscosity_ratio_as_derived() {
        let e = 1e-3;
        for &lam in &[0.0, 0.5, 2.0, 10.0] {
            let err = |e: f64| {
                let c = ShearCapsule::new(e, lam, 0.3);
                let (_, _, tl) = c.axes();
                eprintln!("λ {lam} ε {e}: θ = {:.6}° (analytic {:.6}°)", tl.to_degrees(), c.orientation().to_degrees());
                tl - c.orientation()
            };
            // The analytic angle is exact to O(ε): the difference is O(ε²).
            let (e1, e2) = (err(e), err(0.5 * e));
            assert!((e1 / e2 - 4.0).abs() < 0.2, "λ {lam}: {e1:e} {e2:e}");
            assert!(e1.abs() < 0.1 * e * (209.0 * lam + 276.0) / 80.0);
        }
        // λ → 0: θ = π/4 − 276ε/80; λ → ∞: the tilt grows like 209λε/80.
        let c0 = ShearCapsule::new(e, 0.0, 0.0);
        assert!(((FRAC_PI_4 - c0.orientation()) / e - 3.45).abs() < 1e-12);
        let (a, b) = (ShearCapsule::new(e, 1e3, 0.0), ShearCapsule::new(e, 2e3, 0.0));
        assert!(((a.orientation() - b.orientation()) / (1e3 * e) - 209.0 / 80.0).abs() < 1e-9);
        // Viscous capsules tilt towards the flow.
        let mut prev = FRAC_PI_4;
        for &lam in &[0.0, 1.0, 4.0] {
            let t = ShearCapsule::new(0.01, lam, 0.0).axes().2;
            assert!(t < prev);
            // Ψ' moves the angle only at O(ε²) (through the cos 4θ term).
            assert!((ShearCapsule::new(0.01, lam, 1.0).axes().2 - t).abs() < 100.0 * 0.01 * 0.01);
            prev = t;
        }
    }

    #[test]
    fn deformation_is_25_eps_over_4_to_second_order() {
        for &e in &[1e-3, 2e-3, 4e-3] {
            for &(lam, pp) in &[(0.0, 0.0), (3.0, 0.0), (1.0, 1.0)] {
                let d = ShearCapsule::new(e, lam, pp).deformation();
                let excess = d - 25.0 * e / 4.0;
                // No O(ε²) term: the excess scales like ε³.
                assert!(excess.abs() < 2e4 * e * e * e, "ε {e} λ {lam} Ψ' {pp}: {excess:e}");
            }
        }
        // The bound alone cannot tell ε² from ε³ over this range; the
        // scaling can: doubling ε multiplies the excess by 2³.
        for &(lam, pp) in &[(0.0, 0.0), (3.0, 0.0), (1.0, 1.0)] {
            let excess = |e: f64| ShearCapsule::new(e, lam, pp).deformation() - 25.0 * e / 4.0;
            let ratio = excess(8e-3) / excess(4e-3);
            assert!((ratio - 8.0).abs() < 1.0, "λ {lam} Ψ' {pp}: excess ratio {ratio} (ε² would give 4)");
        }
    }

    #[test]
    fn psi_prime_enters_the_out_of_plane_shape_as_derived() {
        let e = 0.01;
        let f = |pp: f64| ShearCapsule::new(e, 1.0, pp).radius(0.0, 0.0);
        // d r(φ=0)/dΨ' = ε²(25/4)(2 + 3/4 − 49/60).
        let slope = (f(1.0) - f(0.0)) / (e * e);
        assert!((slope - 6.25 * (2.0 + 0.75 - 49.0 / 60.0)).abs() < 1e-9, "{slope}");
        // The equatorial shear-plane shape depends on Ψ' only through the
        // constant and the cos 4θ terms: at θ = π/4 they cancel against each other.
        let g = |pp: f64, t: f64| ShearCapsule::new(e, 1.0, pp).radius(PI / 2.0, t);
        assert!(((g(1.0, 0.0) - g(0.0, 0.0)) / (e * e) - 6.25 * (-49.0 / 60.0 - 0.75)).abs() < 1e-9);
    }

    /// The `n`-point Gauss–Legendre rule on `[−1, 1]` (nodes, weights), exact
    /// for polynomials of degree `2n − 1`: Newton on `P_n` from the Chebyshev
    /// guesses, `P_n` and `P_n'` by the three-term recurrence.
    fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
                loop {
                    let (mut p0, mut p1) = (1.0, x);
                    for k in 2..=n {
                        let k = k as f64;
                        (p0, p1) = (p1, ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k);
                    }
                    let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                    let dx = p1 / dp;
                    x -= dx;
                    if dx.abs() < 1e-15 {
                        return (x, 2.0 / ((1.0 - x * x) * dp * dp));
                    }
                }
            })
            .collect()
    }

    #[test]
    fn gauss_legendre_is_exact_to_degree_2n_minus_1() {
        let rule = gauss_legendre(8);
        for d in 0..16 {
            let q: f64 = rule.iter().map(|&(x, w)| w * x.powi(d)).sum();
            let exact = if d % 2 == 0 { 2.0 / (d as f64 + 1.0) } else { 0.0 };
            assert!((q - exact).abs() < 1e-14, "degree {d}: {q} vs {exact}");
        }
    }

    /// Relative volume error `V/(4π/3) − 1` of the second-order surface.
    /// `r³ sin φ dφ` is a polynomial of degree 12 in `u = cos φ` times `du`
    /// (every term of (6.19)–(6.20) is even in `sin φ`, `cos φ`) and a
    /// trigonometric polynomial of order 12 in `θ`: 8 Gauss–Legendre points in
    /// `u` and 32 equal steps in `θ` integrate it exactly, so what remains is
    /// the shape's own error, not the rule's.
    fn volume_error(c: &ShearCapsule) -> f64 {
        let nt = 32;
        let mut v = 0.0;
        for (u, w) in gauss_legendre(8) {
            let phi = u.acos();
            for j in 0..nt {
                let th = 2.0 * PI * j as f64 / nt as f64;
                v += w * c.radius(phi, th).powi(3) / 3.0;
            }
        }
        v * (2.0 * PI / nt as f64) / (4.0 * PI / 3.0) - 1.0
    }

    /// With `r = 1 + εf₁ + ε²f₂`, `⟨r³⟩ = 1 + 3ε⟨f₁⟩ + ε²⟨3f₂ + 3f₁²⟩ +
    /// ε³⟨6f₁f₂ + f₁³⟩ + …`. `⟨f₁⟩ = 0` and the constant of `w3` makes the
    /// `ε²` term vanish (the `O(ε²)` volume condition); `f₁ ∝ sin 2θ` is odd in
    /// `θ` and `f₂` even, so the `ε³` and `ε⁵` averages vanish too and the
    /// error is exactly `aε⁴ + bε⁶`: doubling `ε` multiplies it by 16. Without
    /// the volume condition it would be `O(ε²)` (ratio 4).
    #[test]
    fn second_order_shape_conserves_volume() {
        for &(lam, pp) in &[(0.0, 0.0), (2.0, 0.5), (10.0, 1.0)] {
            let dv = |e: f64| volume_error(&ShearCapsule::new(e, lam, pp));
            for &e in &[2e-3, 4e-3, 8e-3] {
                let ratio = dv(2.0 * e) / dv(e);
                eprintln!("λ {lam} Ψ' {pp} ε {e}: ΔV/V {:e}, ratio on doubling ε {ratio:.4}", dv(e));
                // 16(1 + O(ε²)): 15.89 at the largest ε here.
                assert!((ratio - 16.0).abs() < 0.5, "λ {lam} Ψ' {pp} ε {e}: ratio {ratio} (ε² gives 4, ε³ 8, ε⁴ 16)");
            }
        }
    }

    /// The tank-treading velocity is tangent to the steady surface (the content
    /// is incompressible and the shape steady) and its surface divergence is the
    /// rate of change of the area of a material element carried round the steady
    /// strain field (membrane material conserved: `h dA` fixed, the membrane being
    /// incompressible in 3-D), both to `O(ε²)`.
    #[test]
    fn tank_treading_is_consistent_with_incompressible_motion() {
        let e = 1e-3;
        let c = ShearCapsule::new(e, 1.0, 0.0);
        let sph = |p: f64, t: f64| [p.sin() * t.cos(), p.sin() * t.sin(), p.cos()];
        let h = 1e-5;
        // Normal of the deformed surface (not normalised) from the two
        // tangents of X(φ, θ), by central differences.
        let normal = |p: f64, t: f64| {
            let xp = c.deformed_position(sph(p + h, t));
            let xm = c.deformed_position(sph(p - h, t));
            let yp = c.deformed_position(sph(p, t + h));
            let ym = c.deformed_position(sph(p, t - h));
            let a = [0, 1, 2].map(|i| (xp[i] - xm[i]) / (2.0 * h));
            let b = [0, 1, 2].map(|i| (yp[i] - ym[i]) / (2.0 * h));
            [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
        };
        let mut worst_n: f64 = 0.0;
        let mut worst_d: f64 = 0.0;
        for &(p, t) in &[(0.7, 0.3), (1.2, 2.0), (1.45, 0.9), (0.4, 4.0), (2.3, 5.5)] {
            let xs = sph(p, t);
            let x = c.deformed_position(xs);
            let v = c.membrane_velocity(x);
            let n = normal(p, t);
            let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let n = n.map(|v| v / nn);
            let vn = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
            worst_n = worst_n.max(vn.abs());
            // Surface divergence of v (its formula holds off the surface too).
            let mut grad = [[0.0; 3]; 3];
            for k in 0..3 {
                let (mut xp, mut xm) = (x, x);
                xp[k] += h;
                xm[k] -= h;
                let (vp, vm) = (c.membrane_velocity(xp), c.membrane_velocity(xm));
                for i in 0..3 {
                    grad[i][k] = (vp[i] - vm[i]) / (2.0 * h);
                }
            }
            let tr = grad[0][0] + grad[1][1] + grad[2][2];
            let nvn: f64 = (0..3).map(|i| (0..3).map(|k| n[i] * grad[i][k] * n[k]).sum::<f64>()).sum();
            let div_s = tr - nvn;
            // Area ratio J_s of the map x → X and its rate along the rigid
            // rotation of the reference point (dx/dt = Ωx, i.e. dθ/dt = −1/2).
            let js = |p: f64, t: f64| {
                let n = normal(p, t);
                (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() / p.sin()
            };
            let dt = 1e-3;
            let rate = 0.5 * (js(p, t - 0.5 * dt).ln() - js(p, t + 0.5 * dt).ln()) / dt;
            worst_d = worst_d.max((div_s - rate).abs());
        }
        eprintln!("max |v·N| = {worst_n:.2e}, max |div_s v − D ln J/Dt| = {worst_d:.2e} (ε = {e})");
        assert!(worst_n < 50.0 * e * e);
        assert!(worst_d < 50.0 * e * e);
        assert_eq!(c.tank_treading_rate(), 0.5);
    }

    #[test]
    fn law_constants_and_numbers() {
        let (eh, pp) = law_constants(&Law::MooneyRivlin(MooneyRivlin::new(2.0, 0.25).unwrap())).unwrap();
        assert!((eh - 3.0 * 1.25).abs() < 1e-12 && (pp - 0.2).abs() < 1e-15);
        let (eh, pp) = law_constants(&Law::NeoHookean(NeoHookean::new(1.0).unwrap())).unwrap();
        assert!((eh - 3.0).abs() < 1e-12 && pp == 0.0);
        // E = 3(Φ + Ψ) = 6(C1 + C2) for Mooney (Φ = 2C1, Ψ = 2C2).
        assert!((young_modulus(2.0, 0.5) - 7.5).abs() < 1e-15 && (psi_prime(2.0, 0.5) - 0.2).abs() < 1e-15);
        assert!((capillary_number(1e-3, 100.0, 1e-5, 0.1) - 1e-5).abs() < 1e-20);
        let r = ShearCapsule::new(0.03, 2.0, 0.0).result();
        eprintln!("{r:?}");
        assert!((r.deformation_first_order - 0.1875).abs() < 1e-15);
        assert!(r.vorticity_axis > 1.0);
        assert_eq!(ShearCapsule::new(0.03, 0.0, 0.0).profile(64).len(), 64);
    }
}
