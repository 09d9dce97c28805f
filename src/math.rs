//! The crate's one small-vector and small-fit vocabulary.
//!
//! Points and vectors of the engine, the meshes and the rigs are plain
//! `[f64; 3]` ([`V3`]): they are stored by the hundred thousand in flat
//! arrays, handed to faer and parry by slice, and a plain array keeps them
//! `Copy`, `Pod`-like and layout-stable. The few operations on them live
//! here, once, as free functions the compiler inlines (the same code as the
//! hand-written copies they replace); code that wants operator syntax
//! converts with [`to_dvec`] / [`from_dvec`] (glam's `DVec3`, the type of
//! rapier and parry). Also here: the signed volume of a tetrahedron and the
//! straight-line least-squares fit that the fitter, the diagnosis and the
//! compression model share.

/// A point or vector in 3-D (mm, N, or whatever the caller's units are).
pub type V3 = [f64; 3];

/// `a − b`.
#[inline]
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a + b`.
#[inline]
pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `s a`.
#[inline]
pub fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// `a · b`.
#[inline]
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a × b`.
#[inline]
pub fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// `|a|`.
#[inline]
pub fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// `a + t (b − a)`.
#[inline]
pub fn lerp(a: V3, b: V3, t: f64) -> V3 {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])]
}

/// The signed volume of the tetrahedron `abcd`, positive when `d` lies on
/// the side of `abc` that the right-hand rule of `a → b → c` points to.
#[inline]
pub fn tet_volume(a: V3, b: V3, c: V3, d: V3) -> f64 {
    dot(sub(b, a), cross(sub(c, a), sub(d, a))) / 6.0
}

/// [`tet_volume`] of the tetrahedron `t` (four node indices into `x`).
#[inline]
pub fn tet_volume_of(x: &[V3], t: [usize; 4]) -> f64 {
    tet_volume(x[t[0]], x[t[1]], x[t[2]], x[t[3]])
}

/// glam's vector of the same point.
#[inline]
pub fn to_dvec(a: V3) -> glam::DVec3 {
    glam::DVec3::from_array(a)
}

/// The plain array of a glam vector.
#[inline]
pub fn from_dvec(v: glam::DVec3) -> V3 {
    v.to_array()
}

/// Least squares `y ≈ a x + b` over paired samples: `(a, b, SSR)`.
///
/// Computed about the mean of `x` (no cancellation in `n Σx² − (Σx)²`).
/// `None` when the slope is not determined: fewer than two samples, `x`
/// constant to rounding (its spread below `1e-12` of its magnitude), or
/// anything non-finite.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<(f64, f64, f64)> {
    if x.len() != y.len() || x.len() < 2 {
        return None;
    }
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let magnitude: f64 = x.iter().map(|v| v * v).sum();
    if !(sxx.is_finite() && sxy.is_finite() && magnitude.is_finite()) || sxx <= 1e-24 * magnitude || sxx == 0.0 {
        return None;
    }
    let a = sxy / sxx;
    let b = my - a * mx;
    let ssr: f64 = x.iter().zip(y).map(|(p, q)| (a * p + b - q).powi(2)).sum();
    ssr.is_finite().then_some((a, b, ssr))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_identities() {
        let (a, b) = ([1.0, 2.0, 3.0], [-2.0, 0.5, 4.0]);
        let c = cross(a, b);
        assert!(dot(c, a).abs() < 1e-12 && dot(c, b).abs() < 1e-12);
        assert_eq!(add(sub(a, b), b), a);
        assert_eq!(scale(a, 2.0), [2.0, 4.0, 6.0]);
        assert_eq!(lerp(a, b, 0.0), a);
        assert_eq!(lerp(a, b, 1.0), b);
        assert!((norm([3.0, 4.0, 12.0]) - 13.0).abs() < 1e-15);
        assert_eq!(from_dvec(to_dvec(a)), a);
        // The unit right-angled tetrahedron, both orientations.
        let o = [0.0; 3];
        let (x, y, z) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        assert!((tet_volume(o, x, y, z) - 1.0 / 6.0).abs() < 1e-15);
        assert!((tet_volume(o, y, x, z) + 1.0 / 6.0).abs() < 1e-15);
        assert_eq!(tet_volume_of(&[x, o, z, y], [1, 0, 3, 2]), tet_volume(o, x, y, z));
    }

    #[test]
    fn linear_fit_is_exact_on_lines_and_refuses_what_it_cannot_fit() {
        let x = [0.0, 1.0, 2.0, 5.0];
        let y: Vec<f64> = x.iter().map(|v| 0.3 * v - 0.1).collect();
        let (a, b, ssr) = linear_fit(&x, &y).unwrap();
        assert!((a - 0.3).abs() < 1e-14 && (b + 0.1).abs() < 1e-14 && ssr < 1e-28);
        // Far from the origin the centred sums keep their accuracy.
        let x: Vec<f64> = (0..50).map(|i| 1e6 + f64::from(i) * 1e-2).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.0 * (v - 1e6) + 7.0).collect();
        let (a, _, _) = linear_fit(&x, &y).unwrap();
        assert!((a - 2.0).abs() < 1e-6, "{a}");
        assert_eq!(linear_fit(&[5.0; 5], &[1.0, 2.0, 3.0, 4.0, 5.0]), None, "x constant");
        assert_eq!(linear_fit(&[1.0], &[1.0]), None, "one sample");
        assert_eq!(linear_fit(&[1.0, f64::NAN], &[1.0, 2.0]), None, "NaN");
        assert_eq!(linear_fit(&[1.0, 2.0], &[1.0]), None, "unpaired");
    }
}
