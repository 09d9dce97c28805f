//! The tissue surface points instruments touch: nodes, and fixed
//! barycentric points inside capsule triangles.

use crate::engine::solver::V3;
use glam::DVec3;

/// glam's vector of a node position (the contact code's short name for
/// [`crate::math::to_dvec`]).
pub(crate) use crate::math::to_dvec as dv;

/// A point of the tissue surface that instruments touch: a node, or a
/// fixed barycentric point inside a surface triangle, moving with the
/// triangle's nodes (`p = Σ wᵢ xᵢ`).
///
/// Why points inside triangles: with contact on nodes only, a tip pressed
/// deep into a coarse capsule pushes the nodes round its surface until they
/// pass behind it, and the tip goes through the net of nodes into the organ.
/// With points inside each triangle the triangle itself is pushed, so the
/// capsule holds the tip at any node spacing. A point's force on the nodes
/// is `wᵢ f` (the gradient through `p`), its Hessian blocks `wᵢ wⱼ H`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    nodes: [usize; 3],
    weights: [f64; 3],
    len: usize,
}

/// Barycentric points each surface triangle adds to the contact
/// ([`surface_points`]): the three points half-way from the centroid to
/// the corners. With the nodes they sample the capsule about four times as
/// densely as the nodes alone (tested: a 10 mm ball then presses 16 mm into
/// the 8 mm lattice spleen without passing through).
pub const TRIANGLE_POINTS: [[f64; 3]; 3] =
    [[2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0], [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0]];

impl SurfacePoint {
    /// A tissue node.
    pub fn node(n: usize) -> Self {
        Self { nodes: [n, n, n], weights: [1.0, 0.0, 0.0], len: 1 }
    }

    /// The point with weights `w` on edge `[a, b]` (`w[0] + w[1] = 1`).
    pub fn on_edge(edge: [usize; 2], w: [f64; 2]) -> Self {
        Self { nodes: [edge[0], edge[1], edge[1]], weights: [w[0], w[1], 0.0], len: 2 }
    }

    /// The point with barycentric weights `w` (summing to 1) of triangle `t`.
    pub fn in_triangle(t: [usize; 3], w: [f64; 3]) -> Self {
        Self { nodes: t, weights: w, len: 3 }
    }

    /// The nodes the point moves with.
    pub fn nodes(&self) -> &[usize] {
        &self.nodes[..self.len]
    }

    fn weights(&self) -> &[f64] {
        &self.weights[..self.len]
    }

    /// `Σ wᵢ²`: the share of the point's penalty on its nodes' diagonal.
    pub fn weight_squared(&self) -> f64 {
        self.weights().iter().map(|w| w * w).sum()
    }

    pub fn position(&self, x: &[V3]) -> DVec3 {
        self.nodes().iter().zip(self.weights()).fold(DVec3::ZERO, |p, (&n, &w)| p + dv(x[n]) * w)
    }

    /// Adds the gradient `g` with respect to the point's position to the
    /// gradient of its nodes.
    pub(super) fn add_gradient(&self, grad: &mut [V3], g: DVec3) {
        for (&n, &w) in self.nodes().iter().zip(self.weights()) {
            for i in 0..3 {
                grad[n][i] += w * g[i];
            }
        }
    }

    /// The stencil Hessian (row-major `(3·len)²`, nodes in order) of a term
    /// whose Hessian with respect to the point's position is `block`.
    pub(super) fn stencil_hessian<'a>(&self, block: &[f64; 9], out: &'a mut [f64; 81]) -> &'a [f64] {
        let m = 3 * self.len;
        for a in 0..self.len {
            for b in 0..self.len {
                let wab = self.weights[a] * self.weights[b];
                for i in 0..3 {
                    for j in 0..3 {
                        out[(3 * a + i) * m + 3 * b + j] = wab * block[3 * i + j];
                    }
                }
            }
        }
        &out[..m * m]
    }
}

/// The contact points of a tissue surface: each of `nodes`, then the
/// [`TRIANGLE_POINTS`] of each of `triangles`.
pub fn surface_points(nodes: &[usize], triangles: &[[usize; 3]]) -> Vec<SurfacePoint> {
    let inside = triangles.iter().flat_map(|&t| TRIANGLE_POINTS.iter().map(move |&w| SurfacePoint::in_triangle(t, w)));
    nodes.iter().map(|&n| SurfacePoint::node(n)).chain(inside).collect()
}

/// The contact points of a tissue surface sampled at the vertices of its
/// 1-to-4 subdivision: each of `nodes`, then the midpoint of each edge of
/// `triangles` (once per edge). Same density as [`surface_points`] claims
/// for the lattice (four times the nodes on a closed triangulation, since
/// `E ≈ 3 V`), evenly spread, with 4 V points of two nodes each instead of
/// 7 V points of up to three: the cheaper sampling of the simulator's
/// graded capsule (`ContactSampling::Edges`).
pub fn edge_points(nodes: &[usize], triangles: &[[usize; 3]]) -> Vec<SurfacePoint> {
    let mut edges: Vec<[usize; 2]> = triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| [t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3])]))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let mid = edges.into_iter().map(|e| SurfacePoint::on_edge(e, [0.5, 0.5]));
    nodes.iter().map(|&n| SurfacePoint::node(n)).chain(mid).collect()
}

/// Points on nodes only.
pub fn node_points(nodes: &[usize]) -> Vec<SurfacePoint> {
    nodes.iter().map(|&n| SurfacePoint::node(n)).collect()
}
