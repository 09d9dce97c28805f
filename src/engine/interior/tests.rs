use super::*;
use crate::math::{norm, sub, V3};
use crate::mechanics::material::{FungDemiray, MembraneLaw};

const GAMMAS: [f64; 4] = [0.0, 0.5, 2.0, 10.0];

fn matmul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

/// Rotation by `angle` about the (normalised) `axis` (Rodrigues).
fn rotation(axis: V3, angle: f64) -> Mat3 {
    let n = norm(axis);
    let (x, y, z) = (axis[0] / n, axis[1] / n, axis[2] / n);
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
        [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
    ]
}

fn diag(l: V3) -> Mat3 {
    [[l[0], 0.0, 0.0], [0.0, l[1], 0.0], [0.0, 0.0, l[2]]]
}

fn identity() -> Mat3 {
    diag([1.0, 1.0, 1.0])
}

/// Deformation gradients covering: identity, near identity, large stretch
/// (principal stretches up to 2 and down to 0.6) with rotations on both
/// sides, simple shear, and volume changes (J from ≈ 0.4 to ≈ 2).
fn test_gradients() -> Vec<Mat3> {
    let r1 = rotation([1.0, 2.0, -0.5], 0.7);
    let r2 = rotation([-0.3, 0.4, 1.0], -1.1);
    let shear = [[1.0, 0.6, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut fs = vec![
        identity(),
        [[1.01, 0.02, -0.01], [0.005, 0.99, 0.015], [-0.02, 0.01, 1.003]],
        diag([2.0, 0.6, 1.0 / 1.2]),
        diag([2.0, 0.6, 1.1]),
        diag([0.6, 0.6, 0.6]),
        diag([1.25, 1.25, 1.25]),
        shear,
    ];
    fs.push(matmul(&r1, &matmul(&diag([2.0, 0.6, 0.9]), &r2)));
    fs.push(matmul(&r2, &matmul(&diag([0.6, 1.5, 1.3]), &r1)));
    fs.push(matmul(&r1, &matmul(&shear, &diag([1.0, 0.7, 1.8]))));
    fs.push(matmul(&r1, &diag([1.0 / 0.6, 0.6, 1.0])));
    fs
}

fn laws() -> Vec<Demiray3d> {
    GAMMAS.iter().map(|&g| Demiray3d::new(2.0e-3, g, 0.2).unwrap()).collect()
}

fn max_abs<'a>(v: impl IntoIterator<Item = &'a f64>) -> f64 {
    v.into_iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
#[allow(clippy::needless_range_loop)] // r, c are flat indices of F as well as of A.
fn stress_and_tangent_match_finite_differences() {
    for law in laws() {
        for f in test_gradients() {
            let (w, p, a) = law.stress_and_tangent(&f).unwrap();
            assert_eq!(w, law.energy_density(&f).unwrap());
            assert_eq!((w, p), law.stress(&f).unwrap());
            let p_scale = max_abs(p.iter().flatten()) + law.mu();
            let a_scale = max_abs(a.iter().flatten());
            let h = 1e-6;
            for r in 0..9 {
                let (i, j) = (r / 3, r % 3);
                let (mut fp, mut fm) = (f, f);
                fp[i][j] += h;
                fm[i][j] -= h;
                let fd = (law.energy_density(&fp).unwrap() - law.energy_density(&fm).unwrap()) / (2.0 * h);
                assert!(
                    (fd - p[i][j]).abs() < 1e-7 * p_scale,
                    "γ = {}, F = {f:?}: P[{i}][{j}] = {} vs FD {fd}",
                    law.gamma(),
                    p[i][j]
                );
                let (_, pp) = law.stress(&fp).unwrap();
                let (_, pm) = law.stress(&fm).unwrap();
                for c in 0..9 {
                    let fd = (pp[c / 3][c % 3] - pm[c / 3][c % 3]) / (2.0 * h);
                    assert!(
                        (fd - a[c][r]).abs() < 1e-6 * a_scale,
                        "γ = {}, F = {f:?}: A[{c}][{r}] = {} vs FD {fd}",
                        law.gamma(),
                        a[c][r]
                    );
                    assert!((a[c][r] - a[r][c]).abs() <= 1e-12 * a_scale, "tangent not symmetric");
                }
            }
        }
    }
}

fn reference_tet() -> [V3; 4] {
    [[0.1, -0.2, 0.05], [1.3, 0.1, -0.1], [0.4, 1.1, 0.2], [0.3, 0.2, 1.4]]
}

fn deformed_tet() -> Vec<V3> {
    // Stretches ≈ 1.6 / 0.7, some shear, J ≠ 1.
    vec![[0.0, -0.1, 0.3], [1.9, 0.3, -0.2], [0.2, 1.2, 0.6], [0.5, 0.1, 1.2]]
}

#[test]
fn element_gradient_and_hessian_match_finite_differences() {
    let e = TetElement::new(0, [0, 1, 2, 3], reference_tet()).unwrap();
    for law in laws() {
        let x = deformed_tet();
        let mut g = [[0.0; 3]; 4];
        let mut h = [[0.0; 12]; 12];
        let w = e.evaluate(&law, &x, &mut g, Some(&mut h)).unwrap();
        assert_eq!(w, e.energy(&law, &x).unwrap());
        let mut g2 = [[0.0; 3]; 4];
        e.evaluate(&law, &x, &mut g2, None).unwrap();
        assert_eq!(g, g2);
        let g_scale = max_abs(g.iter().flatten());
        let h_scale = max_abs(h.iter().flatten());
        assert!(g_scale > 0.0 && h_scale > 0.0);
        let step = 1e-6;
        for n in 0..4 {
            for i in 0..3 {
                let (xp, xm) = crate::testing::nudged(&x, n, i, step);
                let fd = (e.energy(&law, &xp).unwrap() - e.energy(&law, &xm).unwrap()) / (2.0 * step);
                assert!(
                    (fd - g[n][i]).abs() < 1e-7 * g_scale,
                    "γ = {}: grad {n},{i} = {} vs FD {fd}",
                    law.gamma(),
                    g[n][i]
                );
                let (mut gp, mut gm) = ([[0.0; 3]; 4], [[0.0; 3]; 4]);
                e.evaluate(&law, &xp, &mut gp, None).unwrap();
                e.evaluate(&law, &xm, &mut gm, None).unwrap();
                for m in 0..4 {
                    for j in 0..3 {
                        let fd = (gp[m][j] - gm[m][j]) / (2.0 * step);
                        let exact = h[3 * m + j][3 * n + i];
                        assert!(
                            (fd - exact).abs() < 1e-6 * h_scale,
                            "γ = {}: hess [{m},{j}][{n},{i}] = {exact} vs FD {fd}",
                            law.gamma()
                        );
                        assert!((exact - h[3 * n + i][3 * m + j]).abs() <= 1e-12 * h_scale);
                    }
                }
            }
        }
        // Forces of an isolated element balance (translation invariance).
        for i in 0..3 {
            let sum: f64 = g.iter().map(|gn| gn[i]).sum();
            assert!(sum.abs() < 1e-12 * g_scale);
        }
    }
}

#[test]
fn affine_deformation_is_reproduced() {
    let x0 = reference_tet();
    let e = TetElement::new(0, [0, 1, 2, 3], x0).unwrap();
    let f = test_gradients()[7];
    let x: Vec<V3> = x0.iter().map(|p| [0, 1, 2].map(|i| (0..3).map(|j| f[i][j] * p[j]).sum::<f64>())).collect();
    let fe = e.deformation_gradient(&x);
    for i in 0..3 {
        for j in 0..3 {
            assert!((fe[i][j] - f[i][j]).abs() < 1e-13);
        }
    }
    let law = Demiray3d::spleen_default();
    let w = e.energy(&law, &x).unwrap();
    let expect = e.volume * law.energy_density(&f).unwrap();
    assert!((w - expect).abs() < 1e-12 * expect);
    // V0 = |e1 · (e2 × e3)| / 6 for the reference tetrahedron.
    let ed = [sub(x0[1], x0[0]), sub(x0[2], x0[0]), sub(x0[3], x0[0])];
    let triple = ed[0][0] * (ed[1][1] * ed[2][2] - ed[1][2] * ed[2][1])
        - ed[0][1] * (ed[1][0] * ed[2][2] - ed[1][2] * ed[2][0])
        + ed[0][2] * (ed[1][0] * ed[2][1] - ed[1][1] * ed[2][0]);
    assert!((e.volume - triple / 6.0).abs() < 1e-15);
}

#[test]
fn rigid_motion_is_stress_free() {
    let x0 = reference_tet();
    let e = TetElement::new(0, [0, 1, 2, 3], x0).unwrap();
    let r = rotation([0.3, -1.0, 0.8], 2.1);
    let x: Vec<V3> = x0
        .iter()
        .map(|p| {
            let q = [0, 1, 2].map(|i| (0..3).map(|j| r[i][j] * p[j]).sum::<f64>());
            [q[0] + 3.0, q[1] - 1.0, q[2] + 2.0]
        })
        .collect();
    for law in laws() {
        let mut g = [[0.0; 3]; 4];
        let w = e.evaluate(&law, &x, &mut g, None).unwrap();
        // Round-off level relative to μ (a 10 % strain gives W ≈ 1e-2 μ).
        assert!(w.abs() < 1e-13 * law.mu() * e.volume, "γ = {}: W = {w}", law.gamma());
        assert!(g.iter().flatten().all(|v| v.abs() < 1e-12 * law.mu()), "γ = {}: {g:?}", law.gamma());
        // And the law is frame-indifferent: W(RF) = W(F).
        for f in test_gradients() {
            let a = law.energy_density(&f).unwrap();
            let b = law.energy_density(&matmul(&r, &f)).unwrap();
            assert!((a - b).abs() < 1e-12 * (a.abs() + law.mu()));
        }
    }
}

/// Seed 000 eq. (3.1) with the principal stretches `v`.
fn demiray_31(mu: f64, gamma: f64, v: V3) -> f64 {
    let x = v[0] * v[0] + v[1] * v[1] + v[2] * v[2] - 3.0;
    if gamma == 0.0 {
        0.5 * mu * x
    } else {
        mu / (2.0 * gamma) * ((gamma * x).exp() - 1.0)
    }
}

#[test]
fn isochoric_deformations_give_the_seed_law() {
    let r1 = rotation([1.0, 0.0, 1.0], 0.4);
    let r2 = rotation([0.0, 1.0, 0.2], -0.9);
    for law in laws() {
        for l in [0.6f64, 0.8, 1.0, 1.3, 2.0] {
            let v = [l, 1.0 / l.sqrt(), 1.0 / l.sqrt()];
            let w = law.energy_density(&diag(v)).unwrap();
            let expect = demiray_31(law.mu(), law.gamma(), v);
            assert!((w - expect).abs() < 1e-12 * expect.abs().max(law.mu()), "γ = {}, λ = {l}", law.gamma());
        }
        for (l1, l2) in [(2.0, 0.6), (1.5, 1.2), (0.7, 0.8)] {
            let v = [l1, l2, 1.0 / (l1 * l2)];
            let f = matmul(&r1, &matmul(&diag(v), &r2));
            let w = law.energy_density(&f).unwrap();
            let expect = demiray_31(law.mu(), law.gamma(), v);
            assert!((w - expect).abs() < 1e-11 * expect, "γ = {}, v = {v:?}: {w} vs {expect}", law.gamma());
            // The capsule's membrane law (3.5) is (3.1) with v3 = 1/(λ1λ2).
            let membrane = FungDemiray::new(law.mu(), law.gamma()).unwrap().energy(l1, l2).unwrap();
            assert!((w - membrane).abs() < 1e-11 * membrane);
        }
    }
}

#[test]
fn small_strain_limit_is_linear_elasticity() {
    for law in laws() {
        let (mu, kappa) = (law.mu(), law.bulk());
        let (w, p, a) = law.stress_and_tangent(&identity()).unwrap();
        assert_eq!(w, 0.0);
        assert!(p.iter().flatten().all(|v| v.abs() < 1e-15 * mu));
        // A_ijkl = μ(δik δjl + δil δjk) + (κ − 2μ/3) δij δkl.
        let d = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
        for (r, arow) in a.iter().enumerate() {
            for (c, &arc) in arow.iter().enumerate() {
                let (i, j, k, l) = (r / 3, r % 3, c / 3, c % 3);
                let expect =
                    mu * (d(i, k) * d(j, l) + d(i, l) * d(j, k)) + (kappa - 2.0 * mu / 3.0) * d(i, j) * d(k, l);
                assert!((arc - expect).abs() < 1e-12 * kappa, "γ = {}: A[{r}][{c}]", law.gamma());
            }
        }
        // Simple shear by s: W = μ s²/2 + O(s⁴).
        let s = 1e-4;
        let w = law.energy_density(&[[1.0, s, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        assert!((w / (0.5 * mu * s * s) - 1.0).abs() < 1e-6, "γ = {}: shear W = {w}", law.gamma());
        // Uniform dilation by e: W = (κ/2)(tr ε)² = 9κe²/2 + O(e³).
        let e = 1e-5;
        let w = law.energy_density(&diag([1.0 + e; 3])).unwrap();
        assert!((w / (4.5 * kappa * e * e) - 1.0).abs() < 1e-4, "γ = {}: dilation W = {w}", law.gamma());
    }
    let spleen = Demiray3d::spleen_default();
    assert_eq!(spleen.mu(), 2.0e-3);
    assert_eq!(spleen.gamma(), 2.0);
    assert!((spleen.bulk() - 0.2).abs() < 1e-15);
    assert!((spleen.poisson_ratio() - 0.495).abs() < 5e-4, "ν = {}", spleen.poisson_ratio());
    assert_eq!(Demiray3d::new(spleen.mu(), spleen.gamma(), spleen.bulk()).unwrap(), spleen);
}

#[test]
fn gamma_zero_is_the_limit_of_small_gamma() {
    let f = test_gradients()[7];
    let w0 = Demiray3d::new(2.0e-3, 0.0, 0.2).unwrap().stress_and_tangent(&f).unwrap();
    let ws = Demiray3d::new(2.0e-3, 1e-12, 0.2).unwrap().stress_and_tangent(&f).unwrap();
    assert!((w0.0 - ws.0).abs() < 1e-10 * w0.0);
    assert!(w0.1.iter().flatten().zip(ws.1.iter().flatten()).all(|(a, b)| (a - b).abs() < 1e-9 * 2.0e-3));
}

#[test]
fn failures_are_errors_not_inf_or_nan() {
    let law = Demiray3d::new(2.0e-3, 10.0, 0.2).unwrap();
    // λ = 2 at γ = 10 is fine and finite.
    let (w, p, a) = law.stress_and_tangent(&diag([2.0, 0.5, 1.0])).unwrap();
    assert!(w.is_finite() && p.iter().flatten().all(|v| v.is_finite()) && a.iter().flatten().all(|v| v.is_finite()));
    // Far outside: a named overflow error from every entry point.
    let big = diag([9.0, 1.0 / 3.0, 1.0 / 3.0]);
    for err in [
        law.energy_density(&big).unwrap_err(),
        law.stress(&big).unwrap_err(),
        law.stress_and_tangent(&big).unwrap_err(),
    ] {
        assert!(
            matches!(err, InteriorError::Material(MaterialError::EnergyOverflow { law: "demiray-3d", .. })),
            "{err}"
        );
        assert!(err.to_string().contains("overflows"));
    }
    // Overflow in ψ'' = γψ' even though the exponent (0 at F = I) is in range.
    let huge_gamma = Demiray3d::new(10.0, 1e308, 1.0).unwrap();
    let err = huge_gamma.stress(&identity()).unwrap_err();
    assert!(matches!(err, InteriorError::Material(MaterialError::EnergyOverflow { .. })), "{err}");
    // Inverted, collapsed and non-finite deformations.
    let mirror = diag([-1.0, 1.0, 1.0]);
    assert!(
        matches!(law.energy_density(&mirror), Err(InteriorError::Inverted { index: None, volume_ratio }) if volume_ratio == -1.0)
    );
    assert!(matches!(law.stress_and_tangent(&diag([1.0, 0.0, 1.0])), Err(InteriorError::Inverted { .. })));
    let mut nan = identity();
    nan[1][2] = f64::NAN;
    assert!(matches!(law.stress(&nan), Err(InteriorError::NonFinite { index: None })));
    assert!(matches!(law.energy_density(&diag([f64::INFINITY, 1.0, 1.0])), Err(InteriorError::NonFinite { .. })));
    // A strongly compressed but valid element stays finite (γ = 0: no exponential).
    let nh = Demiray3d::new(2.0e-3, 0.0, 0.2).unwrap();
    let (w, p, _) = nh.stress_and_tangent(&diag([1e-3, 1.0, 1.0])).unwrap();
    assert!(w.is_finite() && p.iter().flatten().all(|v| v.is_finite()));

    // Element level: the index is reported.
    let x0 = reference_tet();
    let e = TetElement::new(7, [0, 1, 2, 3], x0).unwrap();
    let mut x = x0.to_vec();
    x[3] = [x0[3][0], x0[3][1], -2.0]; // node 3 pushed through the opposite face
    let mut g = [[0.0; 3]; 4];
    let mut h = [[0.0; 12]; 12];
    let err = e.evaluate(&law, &x, &mut g, Some(&mut h)).unwrap_err();
    assert!(matches!(err, InteriorError::Inverted { index: Some(7), volume_ratio } if volume_ratio < 0.0), "{err}");
    assert!(err.to_string().contains("tetrahedron 7"));
    assert!(matches!(e.energy(&law, &x), Err(InteriorError::Inverted { index: Some(7), .. })));
    x[3][0] = f64::NAN;
    assert!(matches!(e.evaluate(&law, &x, &mut g, None), Err(InteriorError::NonFinite { index: Some(7) })));

    // Reference tetrahedra: flat, collapsed, non-finite, negatively oriented.
    let flat = [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, 0.0]];
    assert!(matches!(TetElement::new(3, [0, 1, 2, 3], flat), Err(InteriorError::Degenerate { index: 3, .. })));
    let point = [[1.0; 3]; 4];
    assert!(matches!(TetElement::new(4, [0, 1, 2, 3], point), Err(InteriorError::Degenerate { index: 4, .. })));
    let mut bad = reference_tet();
    bad[2][1] = f64::NAN;
    assert!(matches!(TetElement::new(5, [0, 1, 2, 3], bad), Err(InteriorError::Degenerate { .. })));
    let mut swapped = reference_tet();
    swapped.swap(1, 2);
    assert!(matches!(
        TetElement::new(6, [0, 2, 1, 3], swapped),
        Err(InteriorError::InvertedReference { index: 6, volume, .. }) if volume < 0.0
    ));

    // Parameters.
    assert!(Demiray3d::new(-1.0, 1.0, 1.0).is_err());
    assert!(Demiray3d::new(0.0, 1.0, 1.0).is_err());
    assert!(Demiray3d::new(1.0, -0.1, 1.0).is_err());
    assert!(Demiray3d::new(1.0, f64::INFINITY, 1.0).is_err());
    assert!(Demiray3d::new(1.0, 1.0, 0.0).is_err());
    assert!(matches!(
        Demiray3d::new(1.0, 1.0, f64::NAN),
        Err(MaterialError::InvalidParameter { law: "demiray-3d", name: "bulk", .. })
    ));
    assert!(Demiray3d::new(1.0, 0.0, 1.0).is_ok());
}
