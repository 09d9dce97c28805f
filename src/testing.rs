//! Helpers shared by the unit tests (compiled for `cargo test` only): the
//! finite-difference stencils that every hand-coded derivative is checked
//! against, written once.

use crate::math::V3;

/// The positions `x` with coordinate `i` of node `n` moved by `+h` and by
/// `−h`: the two points of a central difference.
pub fn nudged(x: &[V3], n: usize, i: usize, h: f64) -> (Vec<V3>, Vec<V3>) {
    let (mut plus, mut minus) = (x.to_vec(), x.to_vec());
    plus[n][i] += h;
    minus[n][i] -= h;
    (plus, minus)
}

/// The central-difference gradient of `f` at `x`, `(f(x + h e) − f(x − h e)) / 2h`
/// for every nodal coordinate (error O(h²)).
pub fn central_gradient(x: &[V3], h: f64, f: impl Fn(&[V3]) -> f64) -> Vec<V3> {
    (0..x.len())
        .map(|n| {
            std::array::from_fn(|i| {
                let (plus, minus) = nudged(x, n, i, h);
                (f(&plus) - f(&minus)) / (2.0 * h)
            })
        })
        .collect()
}

#[test]
fn central_gradient_of_a_quadratic_is_exact() {
    let x = vec![[1.0, -2.0, 0.5], [0.0, 3.0, -1.0]];
    let f = |y: &[V3]| y.iter().flatten().map(|v| v * v).sum::<f64>();
    for (g, p) in central_gradient(&x, 1e-3, f).iter().zip(&x) {
        for i in 0..3 {
            assert!((g[i] - 2.0 * p[i]).abs() < 1e-9);
        }
    }
}
